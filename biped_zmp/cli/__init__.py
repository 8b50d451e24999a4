"""The ``biped-zmp`` command line."""
