"""``python -m gimbalpin.bench``: the benchmark suite."""

import sys

from .runner import main

sys.exit(main())
