"""Shared fixtures: one nominal robot per test session, and random poses within travel."""

from __future__ import annotations

import numpy as np
import pytest

from smarpod_pin import SmarPod


def pytest_configure(config: pytest.Config) -> None:
    # The C kernels loaded (built on a fresh machine) before the first test, so that their
    # one-line build message on stderr lands in no test's captured output.
    from smarpod_pin.compiled import load_all

    load_all()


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
