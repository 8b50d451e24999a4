"""``python -m biped_zmp``: the ``biped-zmp`` command line."""

import sys

from biped_zmp.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
