"""``python -m agents.bench``: the same as ``occgrid-bench``."""

import sys

from agents.bench.cli import main

sys.exit(main())
