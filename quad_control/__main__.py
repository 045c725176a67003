import sys

from quad_control.cli import main

sys.exit(main())
