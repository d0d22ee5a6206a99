"""``python -m sea_hil.cli``."""

import sys

from sea_hil.cli import main

sys.exit(main())
