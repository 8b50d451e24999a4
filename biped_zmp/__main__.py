import sys

from biped_zmp.cli.main import main

sys.exit(main())
