"""The benchmark suite (``gimbalpin bench``): every figure a ratio against a same-run baseline.

:mod:`.runner` runs the suite and reports; :mod:`.cases` and :mod:`.peers` hold the cases;
:mod:`.timing` the timing and agreement helpers.
"""

from ..errors import BenchError
from .runner import main, run_suite

__all__ = ["BenchError", "main", "run_suite"]
