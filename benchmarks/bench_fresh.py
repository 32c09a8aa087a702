"""Calls as a user gets them: each path's first call in a fresh process, with a cold and a warm
kernel cache, beside its warm calls; single calls against a bare ``pin.forwardKinematics``.

Run: ``.venv/bin/python benchmarks/bench_fresh.py`` (``--runs N`` fresh processes per cache
state, default 5; medians). Each fresh process builds a robot, then times the first call of
each path in turn (no batch call before the single calls) and then its warm calls (median
of 2000 for single calls, best of 5 for batches of 1e4 poses), and says which path ran
(compiled C or numpy / Python). The warm cache is the user's (``smarpod-pin kernels``
fills it); the cold one an empty folder (``SMARPOD_PIN_CACHE``), so the first call of
each library compiles it, as on a fresh install. Targets: a first call within 150 ms of a
warm one (warm cache) and within 2 s (cold cache); single calls: ``igm`` <= 4x the floor,
``dgm`` with a guess <= 10 us, ``reachable`` limits only <= 20 us, with collisions <= 100 us,
``jacobian`` <= 20 us.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from _timing import print_rows

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}

SCRIPT = r"""
import json, sys, time
import numpy as np
import pinocchio as pin
from smarpod_pin import Pose, Scene, SmarPod, compiled

robot = SmarPod.nominal()
sem = robot.with_scene(Scene.from_file(sys.argv[2]))
pose = Pose.from_mm_deg(x=0.5, z=-1.0, rx=2.0, rz=5.0)
data = np.load(sys.argv[1])  # made by the parent: no kernel is loaded before the first calls
P, Q, qa = data["P"], data["Q"], data["qa"]
out = {}

def median(fn, n=2000):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter(); fn(); ts.append(time.perf_counter() - t0)
    return sorted(ts)[n // 2]

def best(fn, n=5):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter(); fn(); ts.append(time.perf_counter() - t0)
    return min(ts)

calls = {}
state = {}
calls["igm"] = (lambda: robot.igm(pose), median)
def dgm_first():
    state["prev"] = robot.dgm(qa)
calls["dgm (no guess, then guess = previous)"] = (dgm_first, None)
calls["jacobian"] = (lambda: robot.jacobian(pose), median)
calls["reachable, limits only"] = (lambda: robot.reachable(pose, collisions="none"), median)
calls["reachable, with collisions"] = (lambda: robot.reachable(pose), median)
calls["clearance (SEM scene)"] = (lambda: sem.clearance(pose), lambda f: median(f, 300))
calls["igm_batch, N = 1e4"] = (lambda: robot.igm_batch(P), best)
calls["jacobian_batch, N = 1e4"] = (lambda: robot.jacobian_batch(P), best)
calls["singularity_measures, N = 1e4"] = (lambda: robot.singularity_measures(P), best)
calls["dgm_batch, N = 1e4"] = (lambda: robot.dgm_batch(Q), best)
calls["reachable_batch with collisions, N = 1e4"] = (lambda: robot.reachable_batch(P), best)
for name, (fn, warm) in calls.items():
    t0 = time.perf_counter(); fn(); first = time.perf_counter() - t0
    if name.startswith("dgm ("):
        warm_t = median(lambda: robot.dgm(qa, guess=state["prev"]))
    else:
        warm_t = warm(fn)
    out[name] = [first, warm_t]
m, d, q = robot.model, robot.model.createData(), pin.neutral(robot.model)
out["floor"] = median(lambda: pin.forwardKinematics(m, d, q), 20000)
out["paths"] = {k: compiled.kernels(v) is not None for k, v in
                (("pose", compiled.POSE), ("dgm", compiled.DGM), ("collision", compiled.COLLISION))}
print(json.dumps(out))
"""


def fresh(cache: str | None, runs: int) -> dict[str, object]:
    """Medians over ``runs`` fresh processes (``cache``: an empty cache folder for each, else the user's)."""
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path.insert(0, os.path.join(here, "..", "tests"))
    from conftest import random_poses_within_travel

    from smarpod_pin import Pose, SmarPod

    robot = SmarPod.nominal()
    P = random_poses_within_travel(robot, 10_000, seed=3)
    qa = robot.igm(Pose.from_mm_deg(x=0.51, z=-1.0, rx=2.0, rz=5.0))[:, :2].copy()
    inputs = os.path.join(tempfile.mkdtemp(prefix="smarpod-bench-"), "inputs.npz")
    np.savez(inputs, P=P, Q=robot.igm_batch(P)[:, :, :2].copy(), qa=qa)
    scene = os.path.join(here, "..", "examples", "sem_scene.toml")
    samples = []
    for _ in range(runs):
        env = dict(ENV)
        if cache is not None:
            env["SMARPOD_PIN_CACHE"] = tempfile.mkdtemp(prefix="smarpod-cold-", dir=cache)
        run = subprocess.run([sys.executable, "-c", SCRIPT, inputs, scene], check=True, capture_output=True,
                             text=True, env=env)
        samples.append(json.loads(run.stdout))
    out: dict[str, object] = {"paths": samples[0]["paths"]}
    for k, v in samples[0].items():
        if k == "paths":
            continue
        if isinstance(v, list):
            out[k] = [sorted(s[k][i] for s in samples)[runs // 2] for i in range(2)]
        else:
            out[k] = sorted(s[k] for s in samples)[runs // 2]
    return out


def _fmt(t: float) -> str:
    return f"{t * 1e6:.2f} us" if t < 1e-3 else f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s"


#: Targets of the warm single calls: (text, test of (warm call, floor) [s]).
TARGETS = {
    "igm": ("<= 4x floor", lambda t, f: t <= 4 * f),
    "dgm (no guess, then guess = previous)": ("<= 10 us", lambda t, f: t <= 10e-6),
    "jacobian": ("<= 20 us", lambda t, f: t <= 20e-6),
    "reachable, limits only": ("<= 20 us", lambda t, f: t <= 20e-6),
    "reachable, with collisions": ("<= 100 us", lambda t, f: t <= 100e-6),
}
#: The library each path runs (the first word of its name).
LIBRARY = {"igm": "pose", "jacobian": "pose", "dgm": "dgm", "clearance": "collision", "singularity": "pose"}


def _path(name: str, paths: dict[str, bool]) -> str:
    first = name.split()[0].split("_")[0]
    lib = "pose" if name.startswith("reachable, limits") else LIBRARY.get(first, "collision")
    return "compiled (C)" if paths.get(lib, False) else "numpy / Python (no C compiler)"


def _label(name: str) -> str:
    """``name`` with its function in back quotes: ``igm_batch, N = 1e4`` -> ```igm_batch`, N = 1e4``."""
    head, _, tail = name.partition(",")
    word, _, rest = head.partition(" ")
    return f"`{word}`{(' ' + rest) if rest else ''}{(',' + tail) if tail else ''}"


def results(runs: int = 5) -> list[dict[str, object]]:
    """Rows of the performance table: warm single calls in a fresh process, first calls cold and warm."""
    warm = fresh(None, runs)
    with tempfile.TemporaryDirectory() as tmp:
        cold = fresh(tmp, max(3, runs // 2))
    floor = float(warm["floor"])  # type: ignore[arg-type]
    paths: dict[str, bool] = warm["paths"]  # type: ignore[assignment]
    calls = [(k, v) for k, v in warm.items() if isinstance(v, list)]
    rows: list[dict[str, object]] = []
    for name, (_, t) in calls:
        label, ok = TARGETS.get(name, ("", None))
        single = "N =" not in name
        rows.append({
            "what": f"{_label(name)}, warm call in a fresh process (no batch call before), "
                    f"{_path(name, paths)}",
            "figure": _fmt(t), "baseline": f"bare `pin.forwardKinematics` {_fmt(floor)}" if single else "",
            "ratio": f"{t / floor:.1f}x floor" if single else "", "target": label,
            "ok": True if ok is None else ok(t, floor),
        })
    for name, (first, t) in calls:
        c_first = cold[name][0]  # type: ignore[index]
        rows.append({
            "what": f"first {_label(name)} of a process, warm cache / cold cache (the first call of each "
                    "library compiles it)", "figure": f"{_fmt(first)} / {_fmt(c_first)}",
            "baseline": f"warm call {_fmt(t)}",
            "ratio": f"+{_fmt(max(first - t, 0.0))} / +{_fmt(max(c_first - t, 0.0))}",
            "target": "<= +150 ms / <= 2 s", "ok": first - t <= 0.15 and c_first <= 2.0,
        })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    print_rows(results(args.runs))


if __name__ == "__main__":
    main()
