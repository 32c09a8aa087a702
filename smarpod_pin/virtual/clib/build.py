r"""Build ``libsmarpod.so.1``: cffi's embedding mode, the system C compiler, a per-interpreter cache.

The library is the vendor's C interface (:mod:`smarpod_pin.virtual.clib.api`) in front of
:mod:`smarpod_pin.virtual.smarpod`. cffi writes the C source of an embedded Python module
whose ``extern "Python"`` functions :mod:`smarpod_pin.virtual.clib.bridge` answers; this
module adds the exported C functions (each one starts Python if needed, then calls its
Python twin), compiles both with the system compiler (:func:`smarpod_pin.cbuild.compiler`) and
keeps the result in a folder of the package's cache (:func:`smarpod_pin.cbuild.cache_root`):

``$SMARPOD_PIN_CACHE/libsmarpod/KEY/`` (default ``$XDG_CACHE_HOME/smarpod-pin``, else
``~/.cache/smarpod-pin``), holding ``libsmarpod.so.1``, ``libsmarpod.so`` (a link to it),
``SmarPod.h`` and ``build.json``. ``KEY`` names the package version and the interpreter
(version, ``sys.executable``) and hashes everything the library is made of, so a new version
of either builds a new library and an unchanged pair reuses the old one (the hash:
:func:`smarpod_pin.cbuild.digest`). A build runs in a temporary folder beside the final one
(:func:`smarpod_pin.cbuild.staging`), renamed onto it at the end: concurrent builds never
see each other's half-written files, the first rename wins and the others use its result.

Two cases:

- **a shared ``libpython`` exists** (pyenv, conda, python.org builds, Fedora; Debian's and
  Ubuntu's ``/usr/bin/python3`` too, whose executable holds the runtime but whose shared
  library ``libpython3.Y`` is installed, and loaded by pinocchio's extension modules anyway):
  the library links it, with a run path to its folder. Loaded into a Python process it uses
  that process's interpreter (the executable's symbols, or the same ``libpython`` already
  loaded, come first); loaded by a C or C++ program it starts one, as if it were
  ``sys.executable`` (its virtual environment and site folders, editable installs included),
  after making ``libpython``'s symbols global (extension modules need them).
- **no shared ``libpython``**: the library links none and takes the interpreter's symbols from
  the process that loads it. It works loaded into a Python process of that interpreter
  (ctypes, Odemis); a C program cannot load it. ``build.json`` says which case it is
  (``"libpython": "shared"`` or ``"static"``).

In both cases a library loaded into a Python process of another version refuses every call
(``SMARPOD_OTHER_ERROR``, one line on stderr): the library is built per interpreter.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

from ... import cbuild
from ...cbuild import cache_root, compiler
from ...exceptions import SmarPodError
from . import api

#: The library's file name (its soname) and the unversioned link beside it.
SONAME: str = "libsmarpod.so.1"
LINKNAME: str = "libsmarpod.so"
#: The header written beside the library.
HEADER: str = "SmarPod.h"
#: Name of the embedded Python module (the cffi module inside the library).
MODULE: str = "_smarpod_pin_clib"


class LibraryBuildError(SmarPodError):
    """The library could not be built: no C compiler, no ``Python.h``, or the compiler failed.

    Attributes:
        reason: What is missing or what failed, in one line.
        output: The compiler's output (``""`` when it did not run).
    """

    def __init__(self, reason: str, output: str = "") -> None:
        self.reason = reason
        self.output = output
        super().__init__(reason)


@dataclass(frozen=True)
class Interpreter:
    """What the library is built for (the running interpreter).

    Attributes:
        executable: ``sys.executable`` (a virtual environment's own ``python``).
        version: ``"3.11.7"``.
        shared: Whether ``libpython`` is a shared library.
        libpython: Path of the shared ``libpython`` (``""`` when static).
        include: The folder of ``Python.h``.
        site_dirs: The site folders this interpreter imports from (the package's own first).
    """

    executable: str
    version: str
    shared: bool
    libpython: str
    include: str
    site_dirs: tuple[str, ...]

    @classmethod
    def current(cls) -> Interpreter:
        """The running interpreter."""
        libpython = _libpython()
        shared = bool(libpython)
        here = str(Path(__file__).resolve().parents[3])  # the folder smarpod_pin is imported from
        sites = [here] + [p for p in sys.path if p.endswith(("site-packages", "dist-packages")) and p != here]
        return cls(
            executable=sys.executable, version=".".join(map(str, sys.version_info[:3])), shared=shared,
            libpython=libpython, include=sysconfig.get_paths()["include"], site_dirs=tuple(sites),
        )

    @property
    def major_minor(self) -> str:
        """``"3.11"``."""
        return ".".join(self.version.split(".")[:2])


def _libpython() -> str:
    """The shared ``libpython`` of this interpreter, or ``""`` when there is none.

    The one mapped into this process if any, else ``sysconfig``'s (``LIBDIR``/``INSTSONAME``)
    if the file exists. Debian's ``/usr/bin/python3`` holds the runtime in its executable, but
    Debian ships the shared library too (package ``libpython3.Y``), and pinocchio's extension
    modules load it into that process anyway: the executable's symbols come first in the
    lookup, so every call goes to the running interpreter.
    """
    name = f"libpython{sys.version_info[0]}.{sys.version_info[1]}"
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            for line in maps:
                fields = line.split(maxsplit=5)
                if len(fields) == 6 and Path(fields[5].strip()).name.startswith(name + ".so"):
                    return fields[5].strip()
    except OSError:
        pass
    so = sysconfig.get_config_var("INSTSONAME") or ""
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / so
    return str(path) if so.startswith(name + ".so") and path.is_file() else ""


# -- the C source -----------------------------------------------------------------------------

#: Start-up and host checks, compiled as a file of their own (the full Python C API: the
#: cffi module's file is compiled against the limited one).
_HOST_C = r"""
#include <Python.h>
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <string.h>

static pthread_once_t smarpod_once = PTHREAD_ONCE_INIT;
static int smarpod_start_status = 0;

static void smarpod_start_once(void)
{
    const char *running;
    if (Py_IsInitialized()) {
        /* loaded into a Python process: use its interpreter, if it is the one built for, and if
           no other build of the library answers in it already (two would share one module) */
        PyGILState_STATE gil = PyGILState_Ensure();
        int other = PyDict_GetItemString(PyImport_GetModuleDict(), SMARPOD_MODULE) != NULL;
        PyGILState_Release(gil);
        if (other) {
            fprintf(stderr, "libsmarpod.so.1 (smarpod-pin): another build of the library is loaded in "
                    "this process already: every call of this one fails (load one library only)\n");
            smarpod_start_status = -1;
            return;
        }
        running = Py_GetVersion();
        if (strncmp(running, SMARPOD_PY_VERSION ".", strlen(SMARPOD_PY_VERSION ".")) != 0
                && strncmp(running, SMARPOD_PY_VERSION " ", strlen(SMARPOD_PY_VERSION " ")) != 0) {
            fprintf(stderr, "libsmarpod.so.1 (smarpod-pin): built for Python " SMARPOD_PY_VERSION
                    " (" SMARPOD_EXECUTABLE "), loaded into Python %.20s: every call fails; "
                    "build it with this interpreter (smarpod-pin virtual-lib)\n", running);
            smarpod_start_status = -1;
        }
        return;
    }
    /* a C or C++ program: start the interpreter the library was built with */
    if (SMARPOD_LIBPYTHON[0] != '\0'
            && dlopen(SMARPOD_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD) == NULL
            && dlopen(SMARPOD_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL) == NULL) {
        fprintf(stderr, "libsmarpod.so.1 (smarpod-pin): cannot make %s global: %s\n",
                SMARPOD_LIBPYTHON, dlerror());
        smarpod_start_status = -1;
        return;
    }
    PyConfig config;
    PyStatus status;
    PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0;  /* the host program keeps its signals */
    config.parse_argv = 0;
    status = PyConfig_SetBytesString(&config, &config.program_name, SMARPOD_EXECUTABLE);
    if (!PyStatus_Exception(status))
        status = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (PyStatus_Exception(status)) {
        fprintf(stderr, "libsmarpod.so.1 (smarpod-pin): cannot start Python (" SMARPOD_EXECUTABLE
                "): %s\n", status.err_msg ? status.err_msg : "unknown error");
        smarpod_start_status = -1;
        return;
    }
    PyEval_SaveThread();  /* release the GIL: every call takes it for itself */
}

int smarpod_start(void)
{
    pthread_once(&smarpod_once, smarpod_start_once);
    return smarpod_start_status;
}
"""

_WRAPPERS_HEAD = r"""
#include <stdio.h>

__attribute__((visibility("hidden"))) int smarpod_start(void);
static volatile int smarpod_ready = 0;

static void smarpod_mark_ready(void)
{
    __atomic_store_n(&smarpod_ready, 1, __ATOMIC_SEQ_CST);
}

static Smarpod_Status smarpod_checked(Smarpod_Status status)
{
    /* cffi answers 0 when its initialisation failed: never let that pass for SMARPOD_OK */
    return __atomic_load_n(&smarpod_ready, __ATOMIC_SEQ_CST) ? status : 1u;
}
"""


def _wrapper(f: api.Function) -> str:
    return (f'__attribute__((visibility("default"))) {f.prototype()}\n{{\n'
            f"    if (smarpod_start() != 0)\n        return 1u;  /* SMARPOD_OTHER_ERROR */\n"
            f"    return smarpod_checked({api.PY_PREFIX}{f.name}({f.arg_names}));\n}}\n")


def cdef() -> str:
    """The cffi declarations: the types, one ``extern "Python"`` per function, the ready mark."""
    lines = [api.TYPES, "void smarpod_mark_ready(void);"]
    lines += [f'extern "Python" {f.prototype(api.PY_PREFIX)};' for f in api.FUNCTIONS]
    return "\n".join(lines)


def c_source() -> str:
    """The C code cffi puts before its own: the types, the ready mark and the exported functions."""
    twins = "".join(f"static {f.prototype(api.PY_PREFIX)};\n" for f in api.FUNCTIONS)
    return api.TYPES + _WRAPPERS_HEAD + twins + "\n".join(_wrapper(f) for f in api.FUNCTIONS)


def init_code(interp: Interpreter, version: str) -> str:
    """The Python code the library runs once, inside the interpreter, before its first call."""
    return f"""
import sys
try:
    from smarpod_pin.virtual.clib import bridge as _bridge
except ImportError:
    import site
    for _d in {list(interp.site_dirs)!r}:
        site.addsitedir(_d)
    from smarpod_pin.virtual.clib import bridge as _bridge
from {MODULE} import ffi, lib
_bridge.bind(ffi, lib, {version!r})
lib.smarpod_mark_ready()
"""


def _key(interp: Interpreter, version: str, parts: list[str]) -> str:
    digest = cbuild.digest(version, interp.executable, interp.version, str(interp.shared), interp.libpython,
                           *parts)
    return f"{version}-py{interp.major_minor}-{digest}"


def _defines(interp: Interpreter) -> list[str]:
    def q(s: str) -> str:
        return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'

    return [f"-DSMARPOD_PY_VERSION={q(interp.major_minor)}", f"-DSMARPOD_EXECUTABLE={q(interp.executable)}",
            f"-DSMARPOD_LIBPYTHON={q(interp.libpython)}", f"-DSMARPOD_MODULE={q(MODULE)}"]


def _compile(folder: Path, interp: Interpreter, cc: str, module_c: Path, host_c: Path) -> None:
    cmd = [cc, "-shared", "-fPIC", "-O2", "-pthread", f"-I{interp.include}", *_defines(interp),
           str(module_c), str(host_c), "-o", str(folder / SONAME), f"-Wl,-soname,{SONAME}"]
    if interp.shared:
        libdir = str(Path(interp.libpython).parent)
        cmd += [f"-L{libdir}", f"-lpython{interp.major_minor}", f"-Wl,-rpath,{libdir}"]
    cmd += ["-ldl"]
    try:
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise LibraryBuildError(f"the C compiler {cc} could not run: {exc}") from None
    if run.returncode != 0:
        out = (run.stdout + run.stderr).strip()
        last = out.splitlines()[-1] if out else f"exit status {run.returncode}"
        raise LibraryBuildError(f"the C compiler {cc} failed ({last})", out)


def build_library(folder: str | os.PathLike[str] | None = None, *, force: bool = False) -> Path:
    """Build the library for the running interpreter, or reuse the cached build; its folder.

    Args:
        folder: The cache root (default :func:`cache_root`).
        force: Build again even if the cache holds a build.

    Returns:
        The absolute folder holding ``libsmarpod.so.1``, ``libsmarpod.so`` and ``SmarPod.h``.

    Raises:
        LibraryBuildError: no C compiler, no ``Python.h``, or the compiler failed.
    """
    import cffi

    from ... import __version__

    interp = Interpreter.current()
    root = (Path(folder).expanduser() if folder is not None else cache_root()).resolve()
    source, declarations, init, header = c_source(), cdef(), init_code(interp, __version__), api.header()
    key = _key(interp, __version__, [declarations, source, _HOST_C, init, header, cffi.__version__])
    final = root / "libsmarpod" / key
    if not force and (final / SONAME).is_file():
        return final
    cc = compiler()
    if cc is None:
        raise LibraryBuildError("no C compiler found (set CC, or install one: apt-get install gcc)")
    if not (Path(interp.include) / "Python.h").is_file():
        raise LibraryBuildError(f"no Python.h in {interp.include} (install the Python headers: "
                                f"apt-get install python{interp.major_minor}-dev)")
    with cbuild.staging(final.parent, f".{key}.") as tmp:
        ffi = cffi.FFI()
        ffi.embedding_api("")  # the exported functions are the wrappers of c_source()
        ffi.cdef(declarations)
        ffi.set_source(MODULE, source)
        ffi.embedding_init_code(init)
        module_c = tmp / f"{MODULE}.c"
        with contextlib.redirect_stdout(io.StringIO()):  # cffi says "generating ..."
            ffi.emit_c_code(str(module_c))
        host_c = tmp / "smarpod_host.c"
        host_c.write_text(_HOST_C, encoding="utf-8")
        _compile(tmp, interp, cc, module_c, host_c)
        (tmp / LINKNAME).symlink_to(SONAME)
        (tmp / HEADER).write_text(header, encoding="utf-8")
        info = {"smarpod_pin": __version__, "python": interp.version, "executable": interp.executable,
                "libpython": "shared" if interp.shared else "static", "libpython_path": interp.libpython,
                "site_dirs": list(interp.site_dirs), "cffi": cffi.__version__, "compiler": cc}
        (tmp / "build.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
        for f in (module_c, host_c):
            f.unlink()
        if force and final.exists():
            shutil.rmtree(final, ignore_errors=True)
        try:
            os.rename(tmp, final)
        except OSError:
            if not (final / SONAME).is_file():
                raise
            # another process renamed its build first: use it
    return final


__all__ = [
    "HEADER",
    "LINKNAME",
    "MODULE",
    "SONAME",
    "Interpreter",
    "LibraryBuildError",
    "build_library",
    "c_source",
    "cdef",
    "init_code",
]
