"""``python -m jaxcr.tune``."""

import sys

from jaxcr.tune.cli import main

sys.exit(main())
