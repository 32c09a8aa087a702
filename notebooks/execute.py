"""Execute the notebooks of this folder in place, storing outputs that depend only on the code.

Run: ``python notebooks/execute.py [name.ipynb ...]`` (from anywhere; every notebook by default),
after ``pip install ".[notebooks]"``.

Each notebook runs top to bottom with this folder as its working directory (the previews it
saves go to ``notebooks/output/``, which is not kept), then its stored form is made
reproducible, so that executing it again changes nothing unless the code's results change:

- no execution timestamps in the cells' metadata (``record_timing=False``; old ones removed);
- consecutive stream outputs of a cell merged (how the kernel splits printed text into
  messages depends on timing);
- execution counts 1, 2, ... in cell order, no widget state (the notebooks turn progress bars
  off: ``progress=False``), ``PYTHONHASHSEED=0`` in the kernel (set iteration order fixed).

A stored output holding an absolute path, a memory address, a date or time, a duration, a
progress bar or an error is refused (the notebook is left as it was and the problem named):
fix the cell, do not store it. ``tests/test_docs.py`` checks the stored notebooks the same way
(:func:`problems`) and that two executions give the same outputs.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: What a stored output may not hold: a machine's folders, an object address, a date or a time
#: of day, a duration, a progress bar (its text or its widget).
NONDETERMINISTIC = re.compile(
    r"(/work/|/root/|/tmp/|/home/|/Users/|/private/|[A-Za-z]:\\\\|0x[0-9a-fA-F]{6,}"
    r"|\b20[0-9]{2}-[01][0-9]-[0-3][0-9]\b|\b[0-2][0-9]:[0-5][0-9]:[0-5][0-9]\b"
    r"|[0-9.]+ ?(it/s|s/it)\b|\belapsed\b|Wall time|CPU times|application/vnd\.jupyter\.widget)"
)
_IMAGE = re.compile(r"^image/")


def execute(path: Path, workdir: Path | None = None, timeout: int = 600):
    """``path`` executed with ``workdir`` (default this folder) as working directory, cleaned
    (:func:`clean`); the notebook object, not written."""
    import nbclient
    import nbformat

    nb = nbformat.read(path, as_version=4)
    os.environ["PYTHONHASHSEED"] = "0"  # inherited by the kernel
    client = nbclient.NotebookClient(
        nb, timeout=timeout, kernel_name="python3", record_timing=False,
        resources={"metadata": {"path": str(workdir or HERE)}},
    )
    client.execute()
    return clean(nb)


def clean(nb):
    """``nb`` with no timing metadata, merged streams, counts 1, 2, ... and no widget state."""
    nb.metadata.pop("widgets", None)
    count = 0
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        if cell.cell_type != "code":
            continue
        merged = []
        for out in cell.outputs:
            if (out.output_type == "stream" and merged and merged[-1].output_type == "stream"
                    and merged[-1].name == out.name):
                merged[-1].text += out.text
            else:
                merged.append(out)
        cell.outputs = merged
        if cell.source.strip():
            count += 1
            cell.execution_count = count
            for out in cell.outputs:
                if "execution_count" in out:
                    out.execution_count = count
        else:
            cell.execution_count = None
    return nb


def problems(nb, name: str = "") -> list[str]:
    """What in the stored outputs of ``nb`` could differ between machines or runs (or failed)."""
    out = []
    code = [c for c in nb.cells if c.cell_type == "code"]
    for k, cell in enumerate(code):
        if "execution" in cell.metadata:
            out.append(f"{name}: code cell {k} stores its execution times")
        for o in cell.get("outputs", []):
            if o.output_type == "error":
                out.append(f"{name}: code cell {k} stored an error: {o.ename}: {o.evalue}")
                continue
            if o.output_type == "stream":
                texts = [o.text]
                if o.name == "stderr":
                    out.append(f"{name}: code cell {k} prints on stderr: {o.text[:300]!r}")
            else:
                texts = [v if isinstance(v, str) else str(v)
                         for key, v in o.get("data", {}).items() if not _IMAGE.match(key)]
            for text in texts:
                m = NONDETERMINISTIC.search(text)
                if m:
                    at = text[max(0, m.start() - 80):m.end() + 80]
                    out.append(f"{name}: code cell {k} stores {m.group(0)!r}: ...{at}...")
    if "widgets" in nb.metadata:
        out.append(f"{name}: stores widget state")
    return out


def main(names: list[str]) -> int:
    import nbformat

    paths = [HERE / n for n in names] if names else sorted(HERE.glob("*.ipynb"))
    status = 0
    for path in paths:
        nb = execute(path)
        bad = problems(nb, path.name)
        if bad:
            status = 1
            print("\n".join(bad), file=sys.stderr)
            print(f"NOT stored: {path.name} (fix the cells above)", file=sys.stderr)
            continue
        nbformat.write(nb, path)
        print(f"executed {path.name}")
    return status


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
