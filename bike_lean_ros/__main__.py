"""`python -m bike_lean_ros`: the bike-lean command line."""

import sys

from bike_lean_ros.cli import main

sys.exit(main())
