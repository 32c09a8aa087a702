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

Floating-point results differ between CPUs in their last digits (SIMD and BLAS kernels,
about 1e-13 relative here). A notebook whose new outputs :func:`agree` with the stored ones is
left as it is, so re-executing on another machine leaves git clean unless a result really
changed; the docs' output blocks are compared by the same rule (``tests/test_docs.py``).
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

#: A number as printed: an optional sign, digits with an optional decimal point, an optional
#: exponent; not part of a name (``q1``), a version (``3.11.7``) or a unit-suffixed value (``1.5m``).
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w.])")

#: The most significant digits a shown float may have. Results differ between CPUs by up to
#: about 1e-12 relative (observed: 2e-13 on calibrated parameters, from SIMD and BLAS
#: reassociation amplified by the fit's conditioning); the last shown unit of a value with 10
#: significant digits is at least 1e-10 relative, a hundred times that, so the noise can at most
#: flip the last digit of a value that sits on a rounding boundary.
MAX_SHOWN_DIGITS = 10


def _last_unit(token: str) -> float | None:
    """One unit of the last shown digit of a float token (``None`` for an integer: exact)."""
    mantissa, _, exponent = token.lower().partition("e")
    if "." not in mantissa and not exponent:
        return None
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def significant_digits(token: str) -> int:
    """The significant digits of a float token (0 for an integer, which is exact)."""
    if _last_unit(token) is None:
        return 0
    digits = token.lower().partition("e")[0].lstrip("+-").replace(".", "").lstrip("0")
    return len(digits) or 1


def agree(shown: str, printed: str) -> bool:
    """Whether ``printed`` is ``shown`` up to the rounding of the numbers shown.

    The text between numbers must be the same (runs of blanks count as one, so a column that
    widens by a digit still matches); integers (counts, ranks, codes, exit statuses) must be
    equal; a float printed may differ from the one shown by at most one unit of the shown
    value's last digit, the most that a CPU's last-bit noise can move a rounded value (see
    :data:`MAX_SHOWN_DIGITS`).
    """
    if shown == printed:
        return True
    a, b = NUMBER.split(shown), NUMBER.split(printed)
    if len(a) != len(b) or any(" ".join(x.split()) != " ".join(y.split()) for x, y in zip(a, b)):
        return False
    for s, p in zip(NUMBER.findall(shown), NUMBER.findall(printed)):
        unit = _last_unit(s)
        if unit is None or _last_unit(p) is None:
            if s != p:
                return False
        elif abs(float(p) - float(s)) > unit * (1 + 1e-9):
            return False
    return True


def too_precise(text: str) -> list[str]:
    """The floats of ``text`` shown with more than :data:`MAX_SHOWN_DIGITS` significant digits."""
    return [t for t in NUMBER.findall(text) if significant_digits(t) > MAX_SHOWN_DIGITS]


def outputs_agree(stored, new) -> bool:
    """Whether notebook ``new`` has ``stored``'s cells and outputs, texts agreeing (:func:`agree`)
    and everything else (images included) equal."""
    a = [c for c in stored.cells if c.cell_type == "code"]
    b = [c for c in new.cells if c.cell_type == "code"]
    if len(a) != len(b) or any(x.source != y.source for x, y in zip(a, b)):
        return False
    for x, y in zip(a, b):
        if len(x.outputs) != len(y.outputs):
            return False
        for o, n in zip(x.outputs, y.outputs):
            if o.output_type != n.output_type or o.get("name") != n.get("name"):
                return False
            if "text" in o and not agree(o.text, n.get("text", "")):
                return False
            od, nd = o.get("data", {}), n.get("data", {})
            if set(od) != set(nd):
                return False
            for key, value in od.items():
                if isinstance(value, str) and key.startswith("text/"):
                    if not agree(value, nd[key]):
                        return False
                elif value != nd[key]:
                    return False
    return True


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
        if outputs_agree(nbformat.read(path, as_version=4), nb):
            print(f"executed {path.name}: outputs unchanged (to the rounding shown), kept as stored")
            continue
        nbformat.write(nb, path)
        print(f"executed {path.name}")
    return status


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
