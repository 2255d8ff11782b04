"""Run gimbalpin's benchmark suite: `python benchmarks/run.py [--quick] [--json OUT] [--plot OUT]`.

The suite lives in the package (gimbalpin.bench) so that `gimbalpin bench` runs it too; this
script writes the project's recorded results when asked:

    python benchmarks/run.py --json docs/benchmarks.json --plot docs/img/benchmarks.png
"""

import sys

from gimbalpin.bench import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
