"""``python -m biped_zmp``: the ``biped-zmp`` command line."""

import sys

from biped_zmp.cli.main import main

__all__: list[str] = []  # run as a program only

if __name__ == "__main__":
    sys.exit(main())
