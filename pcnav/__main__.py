import sys

from pcnav.cli.main import main

sys.exit(main())
