"""Shared fixtures: one nominal robot per test session, and random poses within travel."""

from __future__ import annotations

import importlib.util
import os
import shutil
import tempfile
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import settings

from smarpod_pin import SmarPod

# Hypothesis draws the same examples on every run and every machine (the README's test command
# gives one verdict, CI included); `pytest --hypothesis-profile=explore --hypothesis-seed=N` draws
# new ones, to look for more input classes that crash (the four property-based test files).
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("repeatable")

# The virtual controller reads its configuration file from the environment; the tests set their own.
os.environ.pop("SMARPOD_PIN_CONFIG", None)


_CACHE: str | None = None


def pytest_configure(config: pytest.Config) -> None:
    # One cache for the session (SMARPOD_PIN_CACHE, inherited by the subprocesses the tests start):
    # the C kernels built from this checkout's sources, before the first test, so that their
    # one-line build message on stderr lands in no test's captured output; libsmarpod.so.1 built
    # there once, so the tests and the docs that load it into this process load the same build.
    global _CACHE
    _CACHE = tempfile.mkdtemp(prefix="smarpod-pin-test-cache-")
    os.environ["SMARPOD_PIN_CACHE"] = _CACHE
    from smarpod_pin.compiled import load_all

    load_all()


def pytest_unconfigure(config: pytest.Config) -> None:
    if _CACHE is not None:
        shutil.rmtree(_CACHE, ignore_errors=True)


@pytest.fixture(scope="session")
def robot() -> SmarPod:
    return SmarPod.nominal()


def smooth_trajectory(n: int) -> np.ndarray:
    """A smooth trajectory of ``n`` poses (n, 6) [m, rad] within travel (steps of a few um)."""
    t = np.linspace(0.0, 1.0, n)
    return np.stack(
        [
            2e-3 * np.sin(2 * np.pi * t),
            2e-3 * np.sin(4 * np.pi * t),
            1e-3 * np.sin(6 * np.pi * t),
            0.05 * np.sin(2 * np.pi * t),
            0.05 * np.sin(6 * np.pi * t),
            0.1 * t,
        ],
        axis=1,
    )


def random_poses_within_travel(robot: SmarPod, n: int, seed: int = 0, scale: float = 1.0) -> np.ndarray:
    """``n`` random poses (n, 6) [m, rad] whose IGM is inside every joint travel.

    Drawn uniformly in a box of +-4 mm and +-8 deg (times ``scale``), kept if within travel.
    """
    rng = np.random.default_rng(seed)
    out = []
    while sum(len(o) for o in out) < n:
        P = rng.uniform(-1, 1, (4 * n, 6)) * scale * np.array([4e-3, 4e-3, 2e-3, *np.radians([8, 8, 8])])
        Q = robot.igm_batch(P)
        out.append(P[robot.limits.within(Q)])
    return np.concatenate(out)[:n]


def virtual_devices(time_scale: float = 0.0):
    """A fixture body for the virtual controller's tests: no configured locator before and after,
    ``"sim:"`` on a clock of ``time_scale``, every handle the test opened closed at its end."""
    import smarpod_pin.virtual as virtual
    import smarpod_pin.virtual.smarpod as smarpod

    virtual.unconfigure()
    virtual.configure("sim:", time_scale=time_scale)
    before = set(virtual.handles())
    yield
    for h in set(virtual.handles()) - before:
        smarpod.Close(h)
    virtual.unconfigure()


def load_module(name: str, path: Path) -> ModuleType:
    """The Python file ``path`` (a script, not a package module) loaded as module ``name``."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def vendor_pose_values(p: object) -> np.ndarray:
    """The six fields of a vendor-style pose (``positionX`` ... ``rotationZ``) as an array [m, rad]."""
    return np.array([p.positionX, p.positionY, p.positionZ, p.rotationX, p.rotationY, p.rotationZ])
