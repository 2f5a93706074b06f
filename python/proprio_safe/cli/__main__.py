"""``python -m proprio_safe.cli``: the ``proprio-safe`` console script."""

import sys

from . import main

sys.exit(main())
