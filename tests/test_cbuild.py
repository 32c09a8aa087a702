"""The build-and-cache step of the C kernels (smarpod_pin.cbuild), on a small library of its own.

Built into a temporary cache folder (``SMARPOD_PIN_CACHE``): compiled once with one line
on stderr, then loaded from the cache without building; a source that does not compile gives
``None`` (the callers' numpy paths) and a ``.failed`` note that later loads do not retry;
no compiler, or ``SMARPOD_PIN_COMPILED=0``, gives ``None``; two processes building the same
library at once both load a complete file (the build is renamed into place).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from smarpod_pin import cbuild


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(cbuild.CACHE_ENV, str(tmp_path))
    monkeypatch.delenv(cbuild.ENABLE_ENV, raising=False)
    return tmp_path


def _library(tmp_path, body: str, name: str = "probe") -> cbuild.CLibrary:
    src = tmp_path / f"{name}.c"
    src.write_text(body)
    return cbuild.CLibrary(name, "double twice(double x);", (src,), "#define FACTOR 2.0")


GOOD = "double twice(double x) { return FACTOR * x; }\n"


@pytest.fixture
def needs_compiler():
    if cbuild.compiler() is None:
        pytest.skip("no C compiler on this machine")


def test_built_once_then_loaded_from_the_cache(cache, capsys, needs_compiler):
    lib = _library(cache, GOOD)
    _, clib = cbuild._load(lib)
    assert clib.twice(1.25) == 2.5
    first = capsys.readouterr().err
    assert "compiling its C kernels 'probe'" in first and str(cbuild.cache_dir()) in first
    assert cbuild.cache_dir().is_relative_to(cache)
    _, clib = cbuild._load(lib)  # a later process: the cache, no build
    assert clib.twice(-3.0) == -6.0 and capsys.readouterr().err == ""
    assert cbuild.status(lib).startswith("probe: built, ")
    edited = _library(cache, GOOD.replace("FACTOR * x", "FACTOR * x + 1.0"))
    assert cbuild._load(edited)[1].twice(1.0) == 3.0  # an edited source builds anew


def test_without_python_headers_a_plain_library_is_opened(cache, monkeypatch, needs_compiler):
    monkeypatch.setattr(cbuild, "_api_mode", lambda: False)  # no Python.h: cffi's ABI mode
    lib = _library(cache, GOOD, "plain")
    _, clib = cbuild._load(lib)
    assert clib.twice(0.5) == 1.0
    assert cbuild.status(lib).endswith((".so", ".dylib"))


EXTENSION = """
static PyObject *twice(PyObject *self, PyObject *x)
{
    return PyFloat_FromDouble(FACTOR * PyFloat_AsDouble(x));
}
static PyMethodDef METHODS[] = {{"twice", twice, METH_O, NULL}, {NULL, NULL, 0, NULL}};
static struct PyModuleDef MODULE = {PyModuleDef_HEAD_INIT, "_smarpod_ext_probe", NULL, -1, METHODS,
                                    NULL, NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__smarpod_ext_probe(void) { return PyModule_Create(&MODULE); }
"""


def test_an_extension_is_built_as_written_and_needs_the_python_headers(cache, monkeypatch, needs_compiler):
    src = cache / "ext_probe.c"
    src.write_text(EXTENSION)
    lib = cbuild.CLibrary("ext_probe", "", (src,), "#include <Python.h>\n#define FACTOR 2.0", extension=True)
    ffi, mod = cbuild._load(lib)  # the module itself, no cffi
    assert ffi is None and mod.twice(1.25) == 2.5 and mod.__name__ == "_smarpod_ext_probe"
    assert cbuild.status(lib).startswith("ext_probe: built, ")
    monkeypatch.setattr(cbuild, "_api_mode", lambda: False)  # no Python.h
    assert cbuild._load(lib) is None
    assert "the Python headers are not installed" in cbuild.status(lib)
    with pytest.raises(cbuild.BuildError, match=r"needs the Python headers \(Python.h\)"):
        cbuild.build(lib)


def test_a_failed_build_falls_back_and_is_not_retried(cache, capsys, needs_compiler):
    lib = _library(cache, "double twice(double x) { return x +; }\n", "broken")
    assert cbuild._load(lib) is None
    err = capsys.readouterr().err
    assert "did not compile" in err and "numpy paths run instead" in err
    assert cbuild._load(lib) is None and capsys.readouterr().err == ""  # the .failed note: no retry
    assert "failed to compile" in cbuild.status(lib)
    with pytest.raises(cbuild.BuildError):
        cbuild.build(lib, quiet=True)


def test_no_compiler_or_disabled_gives_none(cache, monkeypatch):
    lib = _library(cache, GOOD, "absent")
    monkeypatch.setattr(cbuild, "compiler", lambda: None)
    assert cbuild._load(lib) is None and cbuild.status(lib) == "absent: no C compiler"
    with pytest.raises(cbuild.BuildError, match="no C compiler"):
        cbuild.build(lib)
    monkeypatch.setenv(cbuild.ENABLE_ENV, "0")
    assert not cbuild.enabled() and cbuild._load(lib) is None


def test_a_cache_folder_that_cannot_be_written_falls_back(tmp_path, monkeypatch, capsys, needs_compiler):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")  # the cache folder would be below a file: no mkdir there
    monkeypatch.setenv(cbuild.CACHE_ENV, str(blocked))
    lib = _library(tmp_path, GOOD, "nowhere")
    assert cbuild._load(lib) is None
    assert "did not compile" in capsys.readouterr().err


def test_concurrent_builds_load_a_complete_library(cache, needs_compiler):
    src = cache / "race.c"
    src.write_text(GOOD)
    script = textwrap.dedent(f"""
        from pathlib import Path
        from smarpod_pin import cbuild
        lib = cbuild.CLibrary("race", "double twice(double x);", (Path({str(src)!r}),), "#define FACTOR 2.0")
        print(cbuild._load(lib)[1].twice(4.0))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(3)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    assert [o.strip() for o, _ in outs] == ["8.0"] * 3
    leftovers = [p for p in cbuild.cache_dir().iterdir() if p.name.startswith(".")]
    assert leftovers == []  # the temporary build folders are gone


def test_the_package_libraries_are_registered_and_built_ahead(capsys):
    from smarpod_pin import compiled  # noqa: F401 - registers them

    assert {"pose", "dgm", "collision"} <= set(cbuild.REGISTRY)
    assert cbuild.main(["--status"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in out] == list(cbuild.REGISTRY)
