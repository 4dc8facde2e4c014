"""``python -m agents.training CONFIG``: the same as ``occgrid-train CONFIG``."""

import sys

from agents.training.train import main

sys.exit(main())
