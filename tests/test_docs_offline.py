"""The documentation works without a network and says what a reader needs to read it right.

- The site serves everything it loads: no page of a build references an ``http(s)://`` (or
  protocol-relative ``//``) script, stylesheet, frame or image, and each local one exists in the
  build; the maths renderer (MathJax) is one of them. Checked on a one-page site built with the
  documentation's own extensions (``docs/conf.py``), here, and on the whole site by ``.ci/run``
  (``python tests/test_docs_offline.py docs/_build/html``).
- Every ``--help`` block says the terminal width it was printed at (argparse wraps to it).
- Getting started's "Where next" names every guide and every notebook of the index.
"""

from __future__ import annotations

import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest
from conftest import load_module

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: Tags and the attribute that makes the browser fetch something.
FETCHED = {"script": "src", "link": "href", "iframe": "src", "img": "src", "source": "src"}
REMOTE = re.compile(r"^(https?:)?//", re.I)


class _References(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.found: list[tuple[str, str]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        key = FETCHED.get(tag)
        values = dict(attrs)
        if key is None or not values.get(key):
            return
        rel = values.get("rel") or ""
        if tag == "link" and rel not in ("stylesheet", "preload", "icon", "modulepreload"):
            return  # a plain hyperlink (rel="next", "index"...) loads nothing
        self.found.append((tag, str(values[key])))


def offline_problems(site: Path) -> list[str]:
    """What the built site at ``site`` fetches from elsewhere, or misses locally, one line each;
    also a site whose pages load no MathJax of their own."""
    problems: list[str] = []
    mathjax = False
    pages = sorted(site.rglob("*.html"))
    if not pages:
        return [f"{site}: no HTML page (not a built site)"]
    for page in pages:
        parser = _References()
        parser.feed(page.read_text(encoding="utf-8", errors="replace"))
        for tag, ref in parser.found:
            where = f"{page.relative_to(site)}: <{tag}> {ref}"
            if REMOTE.match(ref):
                problems.append(f"{where} is fetched from the network")
                continue
            if ref.startswith(("data:", "#", "mailto:", "javascript:")):
                continue
            local = (page.parent / ref.split("?")[0].split("#")[0]).resolve()
            if not local.is_file():
                problems.append(f"{where} is not in the build")
            elif tag == "script" and "mathjax" in ref.lower():
                mathjax = True
    if not mathjax:
        problems.append(f"{site}: no page loads MathJax from the site itself")
    return problems


def test_a_site_built_with_the_docs_extensions_loads_nothing_from_the_network(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_nb")
    conf = load_module("smarpod_docs_conf", DOCS / "conf.py")
    src, out = tmp_path / "src", tmp_path / "html"
    src.mkdir()
    settings = {k: getattr(conf, k) for k in dir(conf) if k.startswith(("mathjax", "myst_", "nb_"))}
    settings.update(extensions=conf.extensions, html_theme=conf.html_theme)
    (src / "conf.py").write_text("".join(f"{k} = {v!r}\n" for k, v in settings.items()))
    (src / "index.md").write_text("# Maths\n\nInline $e^{i\\pi} + 1 = 0$ and displayed:\n\n"
                                  "$$\n\\dot q_a = J \\nu\n$$\n")
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(src), str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert not offline_problems(out), "\n".join(offline_problems(out))
    html = (out / "index.html").read_text()
    assert "mathjax" in html.lower() and "\\dot q_a" in html  # the maths is there, for the local MathJax


def test_offline_check_finds_a_cdn_script(tmp_path):
    (tmp_path / "_static").mkdir()
    (tmp_path / "_static" / "mathjax.js").write_text("")
    (tmp_path / "a.html").write_text('<script src="_static/mathjax.js"></script>'
                                     '<script src="https://cdn.example/x.js"></script>'
                                     '<link rel="stylesheet" href="//cdn.example/y.css">'
                                     '<link rel="next" href="https://example.org/next.html">'
                                     '<img src="missing.png">')
    problems = offline_problems(tmp_path)
    assert len(problems) == 3, problems
    assert "x.js" in problems[0] and "y.css" in problems[1] and "missing.png" in problems[2]


# -- what the pages say ----------------------------------------------------------------------------
FENCE = re.compile(r"^(`{3,})([^`\n]*)\n(.*?)^\1[ \t]*$", re.M | re.S)


def test_help_blocks_say_the_width_they_were_printed_at():
    """argparse wraps ``--help`` to the terminal (``COLUMNS``): each block shown names its width
    in the paragraph before it, and the docs test prints them at that width (100 columns)."""
    runner = (ROOT / "tests" / "test_docs.py").read_text()
    assert 'os.environ["COLUMNS"] = "100"' in runner
    seen = 0
    for page in sorted(DOCS.rglob("*.md")):
        if "_build" in page.parts:
            continue
        text = page.read_text()
        last = 0
        for m in FENCE.finditer(text):
            before, last = text[last:m.start()], m.end()
            if m[2].strip() != "console" or not re.search(r"^\$ smarpod-pin .*--help\b", m[3], re.M):
                continue
            seen += 1
            paragraph = before.strip().split("\n\n")[-1]
            assert "100 columns" in paragraph, (
                f"{page.relative_to(DOCS)}: the --help block at offset {m.start()} does not say it is "
                f"printed at 100 columns; the paragraph before it: {paragraph!r}")
    assert seen >= 2


def _toctree(caption: str) -> list[str]:
    index = (DOCS / "index.md").read_text()
    for m in FENCE.finditer(index):
        if m[2].strip() == "{toctree}" and f":caption: {caption}" in m[3]:
            return [ln.strip() for ln in m[3].splitlines() if ln.strip() and not ln.startswith(":")]
    raise AssertionError(f"index.md has no toctree captioned {caption!r}")


def test_where_next_names_every_guide_and_notebook():
    text = (DOCS / "getting_started.md").read_text()
    where_next = text[text.index("## Where next"):]
    docs = set(re.findall(r"\{doc\}`(?:[^`<]*<)?([^`>]+)>?`", where_next))
    for doc in [*_toctree("Guides"), *_toctree("Notebooks")]:
        assert doc in docs, f"getting_started.md's Where next does not name {doc}"


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python tests/test_docs_offline.py BUILT_SITE_FOLDER")
    found = offline_problems(Path(sys.argv[1]))
    print("\n".join(found) or f"{sys.argv[1]}: every script, stylesheet and image is served by the site")
    raise SystemExit(1 if found else 0)
