"""``python -m gimbalpin.bench``: the benchmark suite, with the options of ``gimbalpin bench``."""

import sys

from .runner import main

if __name__ == "__main__":
    sys.exit(main())
