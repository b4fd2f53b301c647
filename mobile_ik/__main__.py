"""``python -m mobile_ik``."""

import sys

from .cli import main

sys.exit(main())
