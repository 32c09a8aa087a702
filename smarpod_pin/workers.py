"""Row ranges of a batch run on threads: the ``workers=`` of the batch APIs.

The compiled loops (C, called through cffi) release the GIL, so threads over disjoint
row ranges run in parallel; numpy's elementwise loops release it too. Every row is
computed by the same operations whatever the split, so results do not depend on
``workers``.
"""

from __future__ import annotations

from collections.abc import Callable

from ._validate import integer

#: Fewest rows per thread: below it a thread costs more than it saves.
MIN_ROWS_PER_WORKER = 4096


def check_workers(workers: int | None) -> int:
    """``workers`` checked (``None`` -> 1; an integer >= 1 otherwise)."""
    return 1 if workers is None else integer("workers", workers, lo=1)


def in_chunks(n: int, workers: int | None, run: Callable[[int, int], None]) -> None:
    """Call ``run(start, stop)`` over ``[0, n)`` split into at most ``workers`` ranges.

    One range (no thread) when ``workers`` is ``None`` or 1, or ``n`` is small
    (:data:`MIN_ROWS_PER_WORKER` rows per thread at least). Exceptions propagate.
    """
    w = min(check_workers(workers), max(1, n // MIN_ROWS_PER_WORKER))
    if w <= 1:
        run(0, n)
        return
    from concurrent.futures import ThreadPoolExecutor  # start-up: with the first threaded batch

    step = -(-n // w)
    bounds = [(a, min(a + step, n)) for a in range(0, n, step)]
    with ThreadPoolExecutor(max_workers=len(bounds)) as pool:
        for f in [pool.submit(run, a, b) for a, b in bounds]:
            f.result()
