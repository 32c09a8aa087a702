"""Shared fixtures: one nominal robot per test session, and random poses within travel."""

from __future__ import annotations

import os

import numpy as np
import pytest

from smarpod_pin import SmarPod

# The virtual controller reads its configuration file from the environment; the tests set their own.
os.environ.pop("SMARPOD_PIN_CONFIG", None)


@pytest.fixture(scope="session", autouse=True)
def _library_cache(tmp_path_factory):
    """One cache of ``libsmarpod.so.1`` for the session (``SMARPOD_PIN_CACHE``): the tests and the
    docs that load the library into this process load one and the same build."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SMARPOD_PIN_CACHE", str(tmp_path_factory.mktemp("libsmarpod-cache")))
    yield
    mp.undo()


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
