"""``python -m flangedyn``: the ``flangedyn`` command (flangedyn.cli)."""

import sys

from .cli import main

sys.exit(main())
