"""Run the command line as ``python -m grasp_quality.cli``."""

import sys

from . import main

sys.exit(main())
