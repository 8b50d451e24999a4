"""The controller on a target: generated C99 for the discrete cascade, its in-the-loop check
against the compiled kernel, and a UDP hardware-in-the-loop harness (``docs/embedded.md``)."""
