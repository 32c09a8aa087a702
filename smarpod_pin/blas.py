"""BLAS threads for small dense linear algebra.

The calibration's matrices are small (tens of columns): OpenBLAS's thread dispatch costs
more than it saves on them (``identify`` on 480 poses: 0.31 s with the default threads,
0.14 s with one, on 2 cores; ``benchmarks/bench_calibration.py``). :func:`blas_threads`
pins the BLAS pool for a block of code with threadpoolctl (a well-kept library, the one
scikit-learn uses), and restores it after.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from threadpoolctl import threadpool_limits

from ._validate import integer


@contextlib.contextmanager
def blas_threads(n: int | None) -> Iterator[None]:
    """Run the block with at most ``n`` BLAS threads (``None``: leave the pool as it is)."""
    if n is None:
        yield
        return
    with threadpool_limits(limits=integer("blas_threads", n, lo=1, hi=4096), user_api="blas"):
        yield
