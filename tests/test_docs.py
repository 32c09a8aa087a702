"""The documentation cannot drift from the code.

- Every ```python block of a page in ``docs/`` runs, in order, in one namespace per page;
  what a block prints is compared with the ```text block right after it (the output shown).
  Numbers are compared to the rounding shown (``notebooks/execute.py``'s ``agree``): integers
  exactly, a float within one unit of its last shown digit, because floating-point results differ
  between CPUs in their last bits (about 1e-13 relative) and a rounded value on a rounding
  boundary may flip its last digit; no shown float has more than ``MAX_SHOWN_DIGITS`` (10)
  significant digits, so that unit is always far above that noise (tested below).
  A block that prints must show its output; a ```text block right after a python block is
  always its output.
- Every ```console block runs: ``$ smarpod-pin ...`` lines through the command line (in this
  process), their stdout and stderr compared with the lines below them; ``$ echo $?`` prints
  the previous command's exit status. A ```bash block whose commands are all ``smarpod-pin``
  runs too (each must exit 0). Other shell commands (installing, building) are not run:
  the set-up commands of ``getting_started.md`` are checked to be the README's, verbatim.
- Every public name (``smarpod_pin.__all__`` and the subpackages' ``__all__``) is on an API
  page, and the performance and changelog pages include the README and CHANGELOG.
- Notebooks: stored outputs hold no absolute path, address, timestamp or progress bar, and
  executing one twice gives the same outputs.

Pages run in a scratch folder holding ``examples/`` (a symlink to the repository's), so
they read the example files by ``examples/...`` and write where they like.

Outputs are written by running the code: ``python tests/test_docs.py --update [page.md ...]``
rewrites the output blocks of the pages (all of them by default) with what the code prints.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import os
import re
import shlex
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import load_module

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
NOTEBOOKS = ROOT / "notebooks"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts and "notebooks" not in p.parts)

FENCE = re.compile(r"^(?P<fence>`{3,})(?P<info>[^`\n]*)\n(?P<body>.*?)^(?P=fence)[ \t]*$", re.M | re.S)


@dataclass
class Block:
    info: str  # the fence's info string: "python", "text", "console", "bash", "{note}"...
    body: str
    line: int  # line of the opening fence (1-based)
    start: int  # character offsets of the body in the page
    end: int
    fence_start: int  # character offsets of the whole block, fences included
    fence_end: int


def blocks(text: str) -> list[Block]:
    """The fenced blocks of a Markdown page (a fence of 4 backticks holds fences of 3)."""
    return [
        Block(m["info"].strip(), m["body"], text.count("\n", 0, m.start()) + 1,
              m.start("body"), m.end("body"), m.start(), m.end())
        for m in FENCE.finditer(text)
    ]


def pairs(text: str) -> list[tuple[Block, Block | None]]:
    """Each python block with the text block right after it (only blank lines between), or None."""
    bs = blocks(text)
    out = []
    for k, b in enumerate(bs):
        if b.info != "python":
            continue
        nxt = bs[k + 1] if k + 1 < len(bs) else None
        if nxt is not None and nxt.info == "text" and not text[b.fence_end:nxt.fence_start].strip():
            out.append((b, nxt))
        else:
            out.append((b, None))
    return out


@contextlib.contextmanager
def scratch(tmp: Path):
    """Run in ``tmp`` with ``examples/`` beside, matplotlib off screen, numpy printing reset."""
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np

    (tmp / "examples").symlink_to(ROOT / "examples", target_is_directory=True)
    old = os.getcwd()
    options = np.get_printoptions()
    os.chdir(tmp)
    try:
        yield
    finally:
        os.chdir(old)
        np.set_printoptions(**options)
        import matplotlib.pyplot as plt

        plt.close("all")


def run_python(body: str, namespace: dict, where: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(body, where, "exec"), namespace)
    return out.getvalue()


def run_cli(command: str) -> tuple[int, str]:
    """``smarpod-pin ...`` in this process: exit status, stdout and stderr together."""
    from smarpod_pin.cli import main

    argv = shlex.split(command)
    assert argv[0] == "smarpod-pin", command
    out = io.StringIO()
    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps --help to the terminal: the docs show 100 columns
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            try:
                status = main(argv[1:])
            except SystemExit as exc:  # argparse: --help, --version, a usage error
                status = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 2
    finally:
        if columns is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = columns
    return status, out.getvalue()


def console(body: str) -> list[tuple[str, str, str]]:
    """``(command, expected output, actual output)`` for each ``$ `` line of a console block."""
    lines = body.rstrip("\n").split("\n")
    steps: list[tuple[str, list[str]]] = []
    for line in lines:
        if line.startswith("$ "):
            steps.append((line[2:], []))
        else:
            assert steps, f"output before any command: {line!r}"
            steps[-1][1].append(line)
    out, status = [], None
    for command, expected in steps:
        if command.strip() == "echo $?":
            actual = f"{status}\n"
        else:
            assert command.startswith("smarpod-pin "), f"console blocks run smarpod-pin only: {command!r}"
            status, actual = run_cli(command)
        out.append((command, "\n".join(expected) + ("\n" if expected else ""), actual))
    return out


#: ``notebooks/execute.py``: how notebooks are executed and what their outputs may not hold.
EXECUTE = load_module("notebooks_execute", NOTEBOOKS / "execute.py")


def _lines_match(exp: list[str], act: list[str]) -> bool:
    if not exp:
        return not act
    if exp[0] == "...":
        return any(_lines_match(exp[1:], act[k:]) for k in range(len(act) + 1))
    return bool(act) and EXECUTE.agree(exp[0], act[0]) and _lines_match(exp[1:], act[1:])


def matches(expected: str, actual: str) -> bool:
    """Line by line, numbers to the rounding shown (``agree``), trailing blanks aside; a line
    ``...`` shown stands for any number of lines."""
    exp = [e.rstrip() for e in expected.rstrip("\n").split("\n")]
    act = [a.rstrip() for a in actual.rstrip("\n").split("\n")]
    return _lines_match(exp, act)


def run_page(page: Path, tmp: Path, update: bool = False) -> list[str]:
    """Run every block of ``page`` in order; the mismatches (with ``update``, rewrite the page)."""
    text = page.read_text()
    name = page.relative_to(DOCS if DOCS in page.parents else ROOT).as_posix()
    problems: list[str] = []
    edits: list[tuple[int, int, str]] = []  # (start, end, new text)
    namespace: dict = {"__name__": f"docs.{name}"}
    shown_after = dict((b.start, shown) for b, shown in pairs(text))
    with scratch(tmp):
        for block in blocks(text):
            if block.info == "python":
                shown = shown_after[block.start]
                try:
                    actual = run_python(block.body, namespace, f"{name}:{block.line}")
                except Exception:  # the rest of the page depends on it: stop here
                    problems.append(f"{name}:{block.line}: raises\n{traceback.format_exc()}")
                    break
                if shown is None:
                    if actual:
                        problems.append(f"{name}:{block.line}: prints but shows no output block:\n{actual}")
                        edits.append((block.fence_end, block.fence_end, f"\n\n```text\n{actual}```"))
                elif not matches(shown.body, actual):
                    problems.append(f"{name}:{shown.line}: output differs\n--- shown\n{shown.body}"
                                    f"--- printed\n{actual}")
                    edits.append((shown.start, shown.end, actual))
            elif block.info == "console":
                new, changed = [], False
                for command, expected, actual in console(block.body):
                    if not matches(expected, actual):
                        problems.append(f"{name}:{block.line}: $ {command}\n--- shown\n{expected}"
                                        f"--- printed\n{actual}")
                        changed = True
                        new.append(f"$ {command}\n{actual}")
                    else:
                        new.append(f"$ {command}\n{expected}")
                if changed:
                    edits.append((block.start, block.end, "".join(new)))
            elif block.info == "bash":
                commands = [c for c in block.body.splitlines() if c.strip() and not c.startswith("#")]
                if commands and all(c.startswith("smarpod-pin ") for c in commands):
                    for c in commands:
                        status, out = run_cli(c)
                        if status != 0:
                            problems.append(f"{name}:{block.line}: {c} exited {status}:\n{out}")
    if update and edits:
        for start, end, new in sorted(edits, reverse=True):
            text = text[:start] + new + text[end:]
        page.write_text(text)
    return problems


# -- the pages ---------------------------------------------------------------------------------------
RUN = [p for p in PAGES if any(b.info in ("python", "console", "bash") for b in blocks(p.read_text()))]
RUN.append(ROOT / "README.md")  # the README's tour: run and compared like the pages


@pytest.mark.parametrize("page", RUN, ids=[p.relative_to(DOCS if DOCS in p.parents else ROOT).as_posix()
                                           for p in RUN])
def test_page_examples_run_and_print_what_they_show(page, tmp_path):
    problems = run_page(page, tmp_path)
    assert not problems, "\n\n".join(problems) + "\n\n(python tests/test_docs.py --update rewrites them)"


def test_the_guides_have_examples():
    for page in sorted((DOCS / "guides").glob("*.md")):
        assert page in RUN, f"{page.name} runs no example"


def test_command_line_guide_has_a_section_per_subcommand():
    import argparse

    from smarpod_pin.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    text = (DOCS / "guides" / "command_line.md").read_text()
    for name in sub.choices:
        assert re.search(rf"^## `{name}`", text, re.M), f"command_line.md has no section on {name}"
        run = rf"^\$ smarpod-pin (--\S+ \S+ )*{name}\b"  # global options may come first
        assert re.search(run, text, re.M), f"command_line.md runs no example of {name}"


def _readme_blocks(info: str) -> list[str]:
    return [b.body for b in blocks((ROOT / "README.md").read_text()) if b.info == info]


def test_getting_started_has_the_readme_set_up_commands_verbatim():
    readme = _readme_blocks("bash")
    page = [b.body for b in blocks((DOCS / "getting_started.md").read_text()) if b.info == "bash"]
    setup = [b for b in readme if "python3 -m venv .venv" in b]
    assert len(setup) == 2
    assert any("smarpod-pin demo" in b for b in setup) and any("pytest" in b for b in setup)
    for body in setup:
        assert body in page, f"getting_started.md lacks the README's set-up block:\n{body}"


def test_pages_name_no_developer_files():
    """The docs are the users': no path of the developers' shared folder, no thesis file name."""
    bad = re.compile(r"shared/|conventions\.md|seed/|\b[0-9]{3}_[0-9a-f]{16}\b|\.txt\b")
    for path in [*PAGES, DOCS / "conf.py", *sorted((ROOT / "examples").iterdir())]:
        for k, line in enumerate(path.read_text().splitlines(), 1):
            assert not bad.search(line), f"{path.relative_to(ROOT)}:{k}: {line}"


def test_thesis_cited_by_title_and_laboratory():
    title = "Modeling and experimental validation of a parallel microrobot for biomanipulation"
    for page in PAGES:
        text = page.read_text()
        prose = re.sub(r"[\w./]*[/_.]thesis\b|\bthesis[/_.][\w./]*", "", text)  # not api/thesis, .thesis
        if re.search(r"\bthesis\b", prose, re.I) and page.name not in ("changelog.md", "performance.md"):
            flat = " ".join(text.split())
            assert title in flat, f"{page.name} uses the thesis without its title"
            assert "ISIR" in flat and "Institut des Systèmes Intelligents et de Robotique" in flat, page.name


# -- the API pages -----------------------------------------------------------------------------------
API_PACKAGES = ("smarpod_pin", "smarpod_pin.dgm", "smarpod_pin.workspace", "smarpod_pin.calibration",
                "smarpod_pin.preview", "smarpod_pin.virtual")
API_MODULES = ("pose", "geometry", "exceptions", "velocity", "singularity", "accuracy", "rotations", "units")


def documented_modules() -> set[str]:
    """Modules named by an ``automodule`` directive of an API page."""
    found = set()
    for page in [DOCS / "api.md", *sorted((DOCS / "api").glob("*.md"))]:
        found |= set(re.findall(r"^\.\. automodule:: (\S+)", page.read_text(), re.M))
    return found


def _untracked_modules() -> set[str]:
    """Modules of the package whose file git does not track yet (work in progress in a checkout);
    empty outside a git checkout (an installed copy, CI's fresh clone tracks every file)."""
    import subprocess

    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "--others", "--exclude-standard",
                              "smarpod_pin"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return set()
    if out.returncode != 0:
        return set()
    return {p[:-3].replace("/", ".") for p in out.stdout.split() if p.endswith(".py")}


def test_every_public_name_is_on_an_api_page():
    """Each name of the packages' ``__all__`` is defined in a module that an API page documents.

    (The build also documents a module no page names, at the end of its package's page, so the
    site never lacks a name; this asks for it to be placed. Modules git does not track yet, work
    in progress, are left to their commit.)
    """
    modules = documented_modules()
    pending = _untracked_modules()
    missing = []
    for package in API_PACKAGES:
        pkg = importlib.import_module(package)
        for name in pkg.__all__:
            if name.startswith("__"):
                continue
            obj = getattr(pkg, name)
            home = getattr(obj, "__module__", None) if not isinstance(obj, (int, float, str, tuple)) else None
            if home is None:  # a constant: documented with the module it is defined in
                exports = getattr(pkg, "_EXPORTS", {})
                home = importlib.import_module(exports[name], package).__name__ if name in exports else None
                home = home or package
            if home not in modules and home not in pending:
                missing.append(f"{package}.{name} (defined in {home})")
    for m in API_MODULES:
        if f"smarpod_pin.{m}" not in modules:
            missing.append(f"smarpod_pin.{m}")
    assert not missing, "add an automodule for these to a page of docs/api/: " + ", ".join(missing)


def test_api_index_lists_the_top_level_names():
    """``api.md``'s summary table holds the line that the build replaces by ``smarpod_pin.__all__``."""
    text = (DOCS / "api.md").read_text()
    marker = re.search(r'^PUBLIC_NAMES = "(.*)"$', (DOCS / "conf.py").read_text(), re.M).group(1)
    table = [b.body for b in blocks(text) if b.info == "{eval-rst}" and ".. autosummary::" in b.body]
    assert table and marker in table[0].splitlines()


def test_performance_and_changelog_pages_include_their_sources():
    perf = (DOCS / "performance.md").read_text()
    assert "{include} ../README.md" in perf
    assert ":start-after: <!-- performance-table -->" in perf
    assert ":end-before: <!-- /performance-table -->" in perf
    assert "{include} ../CHANGELOG.md" in (DOCS / "changelog.md").read_text()


def test_every_page_is_in_a_toctree():
    linked = set()
    for page in PAGES:
        for b in blocks(page.read_text()):
            if b.info == "{toctree}":
                base = page.parent.relative_to(DOCS)
                for line in b.body.splitlines():
                    if line.strip() and not line.startswith(":"):
                        linked.add((base / line.strip()).as_posix())
    for page in PAGES:
        doc = page.relative_to(DOCS).with_suffix("").as_posix()
        assert doc == "index" or doc in linked, f"{doc} is in no toctree"
    for nb in sorted(NOTEBOOKS.glob("*.ipynb")):
        assert f"notebooks/{nb.stem}" in linked, f"notebook {nb.name} is in no toctree"


# -- shown numbers ---------------------------------------------------------------------------------
def _shown_outputs() -> list[tuple[str, str]]:
    """``(where, text)`` of every output the docs and notebooks show: the text blocks after python
    blocks, the output lines of console blocks, the stored text outputs of the notebooks."""
    out = []
    for page in [*PAGES, ROOT / "README.md"]:
        text = page.read_text()
        name = page.relative_to(ROOT).as_posix()
        out += [(f"{name}:{shown.line}", shown.body) for _, shown in pairs(text) if shown is not None]
        for b in blocks(text):
            if b.info == "console":
                lines = [line for line in b.body.splitlines() if not line.startswith("$ ")]
                out.append((f"{name}:{b.line}", "\n".join(lines)))
    nbformat = pytest.importorskip("nbformat")
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        code = [c for c in nbformat.read(path, as_version=4).cells if c.cell_type == "code"]
        for k, cell in enumerate(code):
            for o in cell.get("outputs", []):
                texts = [o.text] if "text" in o else [v for key, v in o.get("data", {}).items()
                                                     if key.startswith("text/") and isinstance(v, str)]
                out += [(f"{path.name}: code cell {k}", t) for t in texts]
    return out


def test_shown_floats_hold_no_more_digits_than_the_computation_guarantees():
    """Every float the docs and notebooks show has at most ``MAX_SHOWN_DIGITS`` significant
    digits, so that comparing it to one unit of its last digit (``agree``) holds on every CPU."""
    bad = [f"{where}: {tokens}" for where, text in _shown_outputs() if (tokens := EXECUTE.too_precise(text))]
    assert not bad, "print these rounded (a few significant digits):\n" + "\n".join(bad)


@pytest.mark.parametrize(("shown", "printed", "same"), [
    ("variance factor 0.9842 (rank 36)", "variance factor 0.9842 (rank 36)", True),
    ("variance factor 0.9842 (rank 36)", "variance factor 0.9843 (rank 36)", True),   # one unit
    ("variance factor 0.9842 (rank 36)", "variance factor 0.9844 (rank 36)", False),  # two units
    ("variance factor 0.9842 (rank 36)", "variance factor 0.9842 (rank 37)", False),  # integers exact
    ("step 8.18e-07 sd", "step 8.19e-07 sd", True),
    ("step 8.18e-07 sd", "step 8.18e-06 sd", False),
    ("[ 0.5  0.  -1. ]", "[ 0.5 -0.  -1. ]", True),                                   # -0. is 0.
    ("  A.zero_offset.y   30.8810", "  A.zero_offset.y    30.8811", True),             # column width
    ("python 3.11.7", "python 3.11.8", False),                                        # not a number
    ("z = 1.5m", "z = 1.6m", False),
    ("leg A", "leg B", False),
])
def test_shown_numbers_agree_to_their_rounding(shown, printed, same):
    assert EXECUTE.agree(shown, printed) is same


def test_reexecution_keeps_a_notebook_whose_outputs_moved_only_in_float_noise():
    """``notebooks/execute.py`` stores a notebook again only when an output really changed."""
    nbformat = pytest.importorskip("nbformat")
    stored = nbformat.read(NOTEBOOKS / "calibration.ipynb", as_version=4)
    cell, token = next((c, t) for c in stored.cells if c.cell_type == "code"
                       for o in c.outputs[:1] if "text" in o
                       for t in EXECUTE.NUMBER.findall(o.text) if EXECUTE.significant_digits(t) >= 3)
    unit = EXECUTE._last_unit(token)

    def moved(by: float):
        new = nbformat.from_dict(json.loads(json.dumps(stored)))
        c = new.cells[stored.cells.index(cell)]
        c.outputs[0].text = c.outputs[0].text.replace(token, repr(float(token) + by), 1)
        return new

    assert EXECUTE.outputs_agree(stored, stored)
    assert EXECUTE.outputs_agree(stored, moved(1e-13 * abs(float(token))))  # last-bit noise: kept
    assert not EXECUTE.outputs_agree(stored, moved(3 * unit))               # a real change: stored


def test_too_precise_counts_significant_digits():
    assert EXECUTE.too_precise("0.0005 0.03490658503988659 20.000000000000004 1e-08 123456789") == [
        "0.03490658503988659", "20.000000000000004"]
    assert EXECUTE.significant_digits("0.00606217783") == 9


# -- notebooks ---------------------------------------------------------------------------------------
NOTEBOOK_PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOK_PATHS, ids=[p.stem for p in NOTEBOOK_PATHS])
def test_stored_notebook_outputs_are_clean(path):
    """No absolute path, address, time, progress bar, stderr or error in the stored outputs, and
    the stored form is what ``notebooks/execute.py`` stores (no timings, merged streams)."""
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(path, as_version=4)
    assert not EXECUTE.problems(nb, path.name)
    assert nbformat.writes(EXECUTE.clean(nbformat.read(path, as_version=4))) == nbformat.writes(nb), (
        f"{path.name} is not stored as notebooks/execute.py stores it: run python notebooks/execute.py")


def _outputs(nb) -> list[str]:
    return [json.dumps(c.get("outputs", []), sort_keys=True) for c in nb.cells if c.cell_type == "code"]


def test_notebook_reexecution_is_deterministic(tmp_path):
    """The fastest notebook, executed twice: the same stored outputs, byte for byte (figures too)."""
    pytest.importorskip("nbclient")
    path = NOTEBOOKS / "thesis_reproduction.ipynb"
    runs = []
    for tag in ("first", "second"):
        (tmp_path / tag).mkdir()
        runs.append(EXECUTE.execute(path, tmp_path / tag, timeout=300))
    first, second = (_outputs(nb) for nb in runs)
    assert len(first) == len(second)
    for k, (a, b) in enumerate(zip(first, second)):
        assert a == b, f"code cell {k} differs between two executions"
    assert not EXECUTE.problems(runs[0], path.name)


# -- maintenance -----------------------------------------------------------------------------------
def _update(argv: list[str]) -> int:
    import tempfile

    pages = [Path(a).resolve() for a in argv] or RUN
    status = 0
    for page in pages:
        with tempfile.TemporaryDirectory() as tmp:
            problems = run_page(page, Path(tmp), update=True)
        print(f"{page.relative_to(ROOT)}: {'rewritten' if problems else 'up to date'}")
        for p in problems:
            lines = p.splitlines()
            print("  " + ("\n    ".join(lines) if "raises" in lines[0] else lines[0]))
            status = 1
    return status


if __name__ == "__main__":
    if sys.argv[1:2] != ["--update"]:
        raise SystemExit("usage: python tests/test_docs.py --update [docs/page.md ...]")
    raise SystemExit(_update(sys.argv[2:]))
