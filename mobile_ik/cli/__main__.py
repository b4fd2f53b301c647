"""``python -m mobile_ik.cli``."""

import sys

from .entry import main

sys.exit(main())
