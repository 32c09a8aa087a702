"""Tiny timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping


def best_of(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall time of ``number`` calls of ``fn``, over ``repeat`` runs, per call [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def samples(fn: Callable[[], object], n: int) -> list[float]:
    """Wall time of each of ``n`` calls of ``fn``, in order [s] (for medians and percentiles)."""
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def fmt_time(t: float) -> str:
    """Seconds as a readable string."""
    if t < 1e-6:
        return f"{t * 1e9:.0f} ns"
    if t < 1e-3:
        return f"{t * 1e6:.2f} us"
    if t < 1:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


def print_rows(rows: Iterable[Mapping[str, object]]) -> None:
    """Print rows of the performance table, one line each:
    ``what: figure (baseline) ratio target TARGET`` (no ``target`` part without one), ``MISSED``
    after a row whose target is missed (``ok`` false)."""
    for r in rows:
        target = f" target {r['target']}" if r.get("target") else ""
        missed = "" if r["ok"] else " MISSED"
        print(f"{r['what']}: {r['figure']} ({r['baseline']}) {r['ratio']}{target}{missed}")
