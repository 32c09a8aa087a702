"""The README's performance table, regenerated from the benchmarks in one run.

Run: ``.venv/bin/python benchmarks/perf_table.py`` prints the table (Markdown);
``--write-readme`` also replaces the table in ``README.md`` between its markers
(``<!-- performance-table -->`` and ``<!-- /performance-table -->``). Every row comes from
a benchmark's ``results()``, with its baseline measured in the same run on this machine;
the benchmarks pin numpy's BLAS to one thread, as the library does for its small dense
algebra. Each path is measured as a user gets it: single calls and first calls in fresh
processes, with a cold and a warm kernel cache (``bench_fresh``), every command line
(``bench_startup``), ``robot.dgm`` itself against ``fsolve`` (``bench_dgm``), the Dask
speed-up (``bench_dask``) and the peak memory of each batch path at 1e6 poses
(``bench_memory``); every row names the path that ran (compiled C, or numpy / Python).
Takes about ten minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))  # the tests' pose generators

START, END = "<!-- performance-table -->", "<!-- /performance-table -->"
BENCHMARKS = (
    "bench_fresh", "bench_igm", "bench_dgm", "bench_collisions", "bench_scene", "bench_calibration",
    "bench_startup", "bench_memory", "bench_dask", "bench_server", "bench_clib",
)


def rows() -> list[dict[str, object]]:
    """Every benchmark's rows, in :data:`BENCHMARKS` order."""
    import importlib
    import warnings

    warnings.filterwarnings("ignore", message="The iteration is not making good progress")
    out: list[dict[str, object]] = []
    for name in BENCHMARKS:
        out.extend(importlib.import_module(name).results())
    return out


def table(rs: list[dict[str, object]]) -> str:
    """The Markdown table of ``rs``, with the machine it was measured on."""
    lines = [
        f"Measured by `python benchmarks/perf_table.py` on {os.cpu_count()} cores, "
        f"{platform.machine()}, Python {platform.python_version()} (one BLAS thread):",
        "",
        "| path | figure | baseline (same run) | ratio | target |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rs:
        target = f"{r['target']}{'' if r['ok'] else ' (missed)'}" if r["target"] else ""
        lines.append(f"| {r['what']} | {r['figure']} | {r['baseline']} | {r['ratio']} | {target} |")
    return "\n".join(lines)


def write_readme(text: str, readme: Path = HERE.parent / "README.md") -> None:
    """Replace the table between the markers of ``readme``."""
    src = readme.read_text()
    if START not in src or END not in src:
        raise SystemExit(f"{readme}: no {START} ... {END} markers")
    pattern = re.escape(START) + ".*?" + re.escape(END)
    new = re.sub(pattern, lambda _: f"{START}\n{text}\n{END}", src, flags=re.S)
    readme.write_text(new)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-readme", action="store_true", help="replace the table in README.md")
    args = parser.parse_args()
    text = table(rows())
    print(text)
    if args.write_readme:
        write_readme(text)


if __name__ == "__main__":
    main()
