r"""C sources compiled once into a per-version cache, loaded with cffi: a generic build step.

A :class:`CLibrary` is a C source and the declarations Python calls (cffi's ``cdef``).
:func:`load` returns its ``(ffi, lib)``: from the cache when it was built before (about
1 ms), else built now by the system's C compiler (well under a second for a few hundred
lines; one line on stderr says so) and then loaded; ``None`` when it cannot be built (no
compiler, a failed compilation, or compiled code disabled): the caller then runs its
Python or numpy path, which gives the same results.

How it is built
---------------
- **Where**: :func:`cache_dir`: the package's cache root (:func:`cache_root`:
  ``$SMARPOD_PIN_CACHE`` if set, else ``$XDG_CACHE_HOME/smarpod-pin``, ``~/.cache/smarpod-pin``
  without it; ``libsmarpod.so.1`` is cached there too), then one folder per package version
  and platform (``0.1.0/linux-x86_64-cp311``). A library's files are
  named by a hash of its source, declarations, flags and compiler, so an edited source
  builds anew and never loads stale code.
- **How**: cffi's API mode when the Python headers are installed (a CPython extension
  module: the lowest call overhead, about 0.3 us), else its ABI mode (a plain shared
  library opened with ``ffi.dlopen``). The compiler is ``$CC``, else ``cc``, ``gcc`` or
  ``clang``, called with :data:`CFLAGS`: ``-O2`` without fast-math and without
  contraction of products into fused multiply-adds (``-ffp-contract=off``), so every
  ``+ - * /`` and ``sqrt`` is the IEEE operation written, in the written order, as in
  the numpy and Python paths; the trigonometry is the C library's, as Python's ``math``.
- **Safely**: each build runs in a fresh temporary folder inside the cache and its result
  is renamed into place (:func:`os.replace`, atomic), so concurrent processes never load
  a half-written file; a failed build leaves a ``.failed`` note with the compiler's
  message, and later processes do not retry it (``smarpod-pin kernels`` does).
- **Ahead of time**: ``smarpod-pin kernels`` (or ``python -m smarpod_pin.cbuild``) builds every
  registered library not built yet (a failed one again; ``--force``: all) and prints where
  (``--status`` only reports); ``SMARPOD_PIN_COMPILED=0`` disables compiled code altogether (the Python and
  numpy paths run).

Calls through cffi release the GIL, so threads over disjoint row ranges run in parallel.
"""

from __future__ import annotations

import contextlib
import os
import sys
import sysconfig
import threading
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._version import __version__

#: The package's cache root (overrides the default under ``XDG_CACHE_HOME``): the C kernels and
#: ``libsmarpod.so.1`` (:mod:`smarpod_pin.virtual.clib.build`) are built there.
CACHE_ENV = "SMARPOD_PIN_CACHE"
#: ``0`` (or ``no``, ``false``, ``off``): never build nor load compiled code.
ENABLE_ENV = "SMARPOD_PIN_COMPILED"
#: Compiler flags: IEEE arithmetic as written (no fast-math, no FMA contraction).
CFLAGS: tuple[str, ...] = ("-O2", "-fPIC", "-fno-fast-math", "-ffp-contract=off", "-std=c99")



@dataclass(frozen=True)
class CLibrary:
    """One C library: its name, the declarations Python calls, and its source files.

    Attributes:
        name: Short name (``"pose"``): the cache's file names start with it.
        cdef: The C declarations of the functions Python calls (cffi's ``cdef`` syntax).
        sources: Paths of the C files, compiled as one translation unit (in this order).
        prelude: C text put before them (``#define`` lines of constants the Python side owns),
            or a function returning it (called when the source is needed).
        extension: The sources are a CPython extension module of their own (they define
            ``PyInit__smarpod_<name>``, and may use NumPy's C API): compiled as written with
            the Python and NumPy headers, without cffi (``cdef`` empty); :func:`load` returns
            ``(None, module)``. Built only where the Python headers are installed.
    """

    name: str
    cdef: str
    sources: tuple[Path, ...]
    prelude: str | Callable[[], str] = ""
    extension: bool = False

    def source(self) -> str:
        """The C source: the prelude, then the files, concatenated."""
        prelude = self.prelude() if callable(self.prelude) else self.prelude
        return "\n".join([prelude, *(p.read_text() for p in self.sources)])


#: Libraries :func:`main` builds ahead (registered by the modules that declare them).
REGISTRY: dict[str, CLibrary] = {}
#: Modules :func:`main` imports first: they register their libraries.
PROVIDERS: tuple[str, ...] = ("smarpod_pin.compiled",)
_LOADED: dict[str, tuple[Any, Any] | None] = {}
_LOCK = threading.Lock()


def register(library: CLibrary) -> CLibrary:
    """Add ``library`` to :data:`REGISTRY` (what ``smarpod-pin kernels`` builds)."""
    REGISTRY[library.name] = library
    return library


def enabled() -> bool:
    """``False`` when ``SMARPOD_PIN_COMPILED`` is ``0``, ``no``, ``false`` or ``off``."""
    return os.environ.get(ENABLE_ENV, "1").strip().lower() not in ("0", "no", "false", "off")


def cache_root() -> Path:
    """The package's cache root: ``$SMARPOD_PIN_CACHE``, else ``$XDG_CACHE_HOME/smarpod-pin``,
    else ``~/.cache/smarpod-pin``."""
    root = os.environ.get(CACHE_ENV)
    if root:
        return Path(root).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "smarpod-pin"


def cache_dir() -> Path:
    """The folder of this version's and platform's builds (see the module docstring)."""
    tag = f"{sysconfig.get_platform()}-{sys.implementation.cache_tag}"
    return cache_root() / __version__ / tag


def _which(name: str) -> str | None:
    """``shutil.which`` for a plain name or a path (start-up: without importing shutil)."""
    if os.path.dirname(name):
        return name if os.access(name, os.X_OK) and os.path.isfile(name) else None
    for folder in os.environ.get("PATH", os.defpath).split(os.pathsep):
        path = os.path.join(folder, name)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    return None


def compiler() -> str | None:
    """The C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the ``PATH`` (``None``: none)."""
    cc = os.environ.get("CC", "").split()
    for name in (cc[:1] or []) + ["cc", "gcc", "clang"]:
        found = _which(name)
        if found:
            return found
    return None


def _api_mode() -> bool:
    """Whether the Python headers are installed (cffi's API mode), else the ABI mode."""
    return (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file()


def _headerless(lib: CLibrary) -> bool:
    """``lib`` is a CPython extension and the Python headers are not installed: it is never built
    nor tried (:func:`load` gives ``None``, :func:`build` refuses, ``main`` skips it)."""
    return lib.extension and not _api_mode()


def digest(*parts: str) -> str:
    """A cache key: 16 hex digits, the CRC-32 and Adler-32 (64 bits) of ``parts`` joined by ``NUL``
    (UTF-8, undecodable path bytes kept; start-up: zlib, not hashlib)."""
    data = "\0".join(parts).encode("utf-8", "surrogateescape")
    return f"{zlib.crc32(data):08x}{zlib.adler32(data):08x}"


def _numpy_headers() -> tuple[str, str]:
    """NumPy's C headers folder and version (an extension is built against the NumPy installed)."""
    import numpy

    return numpy.get_include(), numpy.__version__


def _key(lib: CLibrary, cc: str, api: bool) -> str:
    """:func:`digest` of everything the build depends on: a changed source, flag, compiler (or, for
    an extension, NumPy) gives another file name."""
    extra = _numpy_headers() if lib.extension else ()
    return digest(lib.name, lib.cdef, lib.source(), " ".join(CFLAGS), cc, "api" if api else "abi", *extra)


def _paths(lib: CLibrary, cc: str, api: bool) -> tuple[str, Path]:
    """``(module name, file)`` of ``lib``'s build in the cache."""
    module = f"_smarpod_{lib.name}_{_key(lib, cc, api)}"
    if api:
        suffix = sysconfig.get_config_var("EXT_SUFFIX")
    else:
        suffix = ".dylib" if sys.platform == "darwin" else ".so"
    return module, cache_dir() / f"{module}{suffix}"


def _link_flags() -> list[str]:
    if sys.platform == "darwin":
        return ["-bundle", "-undefined", "dynamic_lookup"]
    return ["-shared"]


@contextlib.contextmanager
def staging(parent: Path, prefix: str) -> Iterator[Path]:
    """A fresh temporary folder inside ``parent`` (made if needed), removed at the end with what
    is left in it: a build writes there and renames its result into place (atomic, on the same
    file system), so that no other process ever sees a half-written file.

    Args:
        parent: The folder of the build's result.
        prefix: The start of the temporary folder's name (a dot: hidden).
    """
    import shutil
    import tempfile

    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _compile(lib: CLibrary, cc: str, api: bool, module: str, target: Path) -> None:
    """Build ``lib`` into ``target`` (through a temporary folder, renamed into place)."""
    import io
    import subprocess

    with staging(target.parent, f".{module}-") as tmp:
        if lib.extension:
            c_file = tmp / f"{module}.c"
            c_file.write_text(lib.source())
            includes = ["-I", sysconfig.get_paths()["include"], "-I", _numpy_headers()[0]]
        elif api:
            import cffi  # build time only: loading a built API-mode module needs no cffi import

            ffi = cffi.FFI()
            ffi.cdef(lib.cdef)
            ffi.set_source(module, lib.source())
            c_file = tmp / f"{module}.c"
            with contextlib.redirect_stdout(io.StringIO()):  # cffi says "generating ..." on stdout
                ffi.emit_c_code(str(c_file))
            includes = ["-I", sysconfig.get_paths()["include"]]
        else:
            c_file = tmp / f"{module}.c"
            c_file.write_text(lib.source())
            includes = []
        out = tmp / target.name
        cmd = [cc, *CFLAGS, *includes, str(c_file), "-o", str(out), *_link_flags(), "-lm"]
        run = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if run.returncode != 0:
            raise BuildError(f"{' '.join(cmd)}\n{run.stderr.strip()}")
        os.replace(out, target)


class BuildError(RuntimeError):
    """The compiler failed (its command and message)."""


def _open(lib: CLibrary, api: bool, module: str, path: Path) -> tuple[Any, Any]:
    if api:
        import importlib.util

        # An extension's init function is named after the library, not after its file.
        name = f"_smarpod_{lib.name}" if lib.extension else module
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:  # pragma: no cover - a file we built
            raise ImportError(f"cannot load {path}")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return (None, mod) if lib.extension else (mod.ffi, mod.lib)
    import cffi

    ffi = cffi.FFI()
    ffi.cdef(lib.cdef)
    return ffi, ffi.dlopen(str(path))


def build(lib: CLibrary, quiet: bool = False) -> Path:
    """Build ``lib`` into the cache now (again, if it was there) and return its file.

    Raises:
        BuildError: no C compiler, or the compiler failed (its message).
    """
    cc = compiler()
    if cc is None:
        raise BuildError("no C compiler found ($CC, cc, gcc or clang)")
    if _headerless(lib):
        raise BuildError(f"'{lib.name}' is a CPython extension: it needs the Python headers (Python.h)")
    api = _api_mode()
    module, path = _paths(lib, cc, api)
    failed = path.with_name(path.name + ".failed")
    import time

    t0 = time.perf_counter()
    if not quiet:
        print(f"smarpod-pin: compiling its C kernels '{lib.name}' once into {path.parent} ...",
              file=sys.stderr, flush=True)
    try:
        _compile(lib, cc, api, module, path)
    except (BuildError, OSError) as exc:
        with contextlib.suppress(OSError):  # a cache folder we cannot write: no note either
            failed.parent.mkdir(parents=True, exist_ok=True)
            failed.write_text(str(exc))
        raise BuildError(str(exc)) from exc
    with contextlib.suppress(OSError):
        failed.unlink(missing_ok=True)
    if not quiet:
        print(f"smarpod-pin: '{lib.name}' compiled in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    return path


def load(lib: CLibrary) -> tuple[Any, Any] | None:
    """``(ffi, lib)`` of ``lib``: loaded from the cache, built first if it is not there.

    ``None`` (and the callers' Python or numpy paths) when compiled code is disabled
    (:data:`ENABLE_ENV`), there is no compiler, or its build failed (in this process or
    before: the ``.failed`` note). Loaded once per process.
    """
    if lib.name in _LOADED:
        return _LOADED[lib.name]
    with _LOCK:
        if lib.name not in _LOADED:
            _LOADED[lib.name] = _load(lib)
    return _LOADED[lib.name]


def _load(lib: CLibrary) -> tuple[Any, Any] | None:
    if not enabled():
        return None
    cc = compiler()
    if cc is None:
        return None
    if _headerless(lib):
        return None  # no Python headers: the callers' other paths run
    api = _api_mode()
    module, path = _paths(lib, cc, api)
    if not path.is_file():
        if path.with_name(path.name + ".failed").is_file():
            return None
        try:
            build(lib)
        except BuildError as exc:
            first = str(exc).splitlines()[-1] if str(exc) else "unknown error"
            print(f"smarpod-pin: the C kernels '{lib.name}' did not compile ({first}); the numpy paths "
                  f"run instead (same results). `smarpod-pin kernels` retries.", file=sys.stderr)
            return None
    try:
        return _open(lib, api, module, path)
    except (ImportError, OSError):
        return None


def status(lib: CLibrary) -> str:
    """One line: where ``lib`` is built, or why it is not."""
    if not enabled():
        return f"{lib.name}: disabled ({ENABLE_ENV}={os.environ.get(ENABLE_ENV)})"
    cc = compiler()
    if cc is None:
        return f"{lib.name}: no C compiler"
    if _headerless(lib):
        return f"{lib.name}: not built (a CPython extension; the Python headers are not installed)"
    _, path = _paths(lib, cc, _api_mode())
    if path.is_file():
        return f"{lib.name}: built, {path}"
    failed = path.with_name(path.name + ".failed")
    if failed.is_file():
        return f"{lib.name}: failed to compile ({failed})"
    return f"{lib.name}: not built yet ({path})"


def build_all(status_only: bool = False, force: bool = False) -> int:
    """Build every registered library not built yet (``force``: all of them again; ``status_only``:
    none) and print where each one is, a line each; a failed build's message goes to stderr.
    Returns the exit status: 1 if a build failed, else 0."""
    import importlib

    for name in PROVIDERS:  # the modules that register libraries
        importlib.import_module(name)
    code = 0
    for lib in REGISTRY.values():
        built = status(lib).startswith(f"{lib.name}: built")
        if not status_only and not _headerless(lib) and (force or not built):
            try:
                build(lib)
            except BuildError as exc:
                print(f"{lib.name}: {exc}", file=sys.stderr)
                code = 1
        print(status(lib))
    return code


def main(argv: list[str] | None = None) -> int:
    """``python -m smarpod_pin.cbuild [--status] [--force]``: :func:`build_all` (the command line's
    ``smarpod-pin kernels``)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m smarpod_pin.cbuild", description=main.__doc__)
    parser.add_argument("--status", action="store_true", help="only say what is built and where")
    parser.add_argument("--force", action="store_true", help="build again what is built already")
    args = parser.parse_args(argv)
    return build_all(args.status, args.force)


if __name__ == "__main__":  # the package's module, not this __main__ copy, holds the registry
    from smarpod_pin.cbuild import main as _main

    raise SystemExit(_main())
