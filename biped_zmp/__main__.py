import sys

from biped_zmp.cli import main

sys.exit(main())
