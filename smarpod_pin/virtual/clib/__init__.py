"""``libsmarpod.so.1``: the vendor's C library, answered by the virtual controller.

Control software that drives a SmarPod through the vendor's C library (Odemis with ctypes,
C and C++ programs, the vendor's Python package) loads this library instead, unchanged: it
exports every function of the vendor's header with the same prototypes, the six-double pose
struct and the status codes, and answers each one with :mod:`smarpod_pin.virtual.smarpod`
(the same virtual devices, history and previews as a Python script gets).

- :mod:`~smarpod_pin.virtual.clib.api`: the C interface (prototypes, struct, constants) and
  the header ``SmarPod.h`` written beside the library.
- :mod:`~smarpod_pin.virtual.clib.build`: :func:`build_library` (the cached build,
  ``smarpod-pin virtual-lib`` on the command line).
- :mod:`~smarpod_pin.virtual.clib.bridge`: the Python twin of each C function (inputs read,
  outputs written, every error a status).

Example (a shell)::

    export LD_LIBRARY_PATH="$(smarpod-pin virtual-lib | tail -n 1)${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
"""

from __future__ import annotations

from .build import LibraryBuildError, build_library, cache_root

__all__ = ["LibraryBuildError", "build_library", "cache_root"]
