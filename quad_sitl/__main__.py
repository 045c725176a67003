import sys

from quad_sitl.cli import main

sys.exit(main())
