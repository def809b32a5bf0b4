import sys

from pcnav.cli import main

sys.exit(main())
