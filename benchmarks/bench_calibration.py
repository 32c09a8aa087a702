"""Calibration benchmark: speed of the pieces, and accuracy reached on simulated campaigns.

Run: ``.venv/bin/python benchmarks/bench_calibration.py`` (about 45 s on 2 cores).

Prints: the cost of a robot rebuild against the fit's model copy
(:class:`~smarpod_pin.calibration.kinematics.KinematicsEvaluator`), of one evaluation of
the residuals and Jacobian with each (the old path rebuilt the robot at every evaluation),
of one identification Jacobian (analytic, against central finite differences), of a full
identification (new and old path) and of a D-optimal design; the rank per measurement
kind; and the validation errors of the nominal and the calibrated models for several
campaign sizes and rotation noises (perturbed robot: offsets and platform points 50 um,
tilts 2 mrad, scales 1 %; noise: sensors 1 nm, vision 1 um, interferometer 0.1 um).

Then a bench campaign that breaks the old assumptions (``== bench campaign``): a tracker 25 deg
and 50 mm off ``B`` with its target 8 mm off ``P``, sensor errors of 1 to 3 um (quadratic and
periodic, 1 mm), 2 % of the rows 0.5 mm off; the time of each step (closed-form registration,
the fit, the robust fit and its repetition, the sensor-model selection by BIC and by 5-fold
cross-validation) and the held-out RMS errors reached against the noise (1 um, 20 urad).
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of, fmt_time

from smarpod_pin import CalibrationWarning, Geometry, SmarPod
from smarpod_pin import calibration as cal
from smarpod_pin.blas import blas_threads
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.kinematics import Kinematics, KinematicsEvaluator
from smarpod_pin.calibration.models import ModelState
from smarpod_pin.calibration.parameters import deviation_vector, with_deviation_vector

SEEDS = 4


def _rebuilt_state(
    self: cal.Problem, theta: np.ndarray, params: cal.ParameterSet | None = None
) -> ModelState:
    """The old path of :meth:`Problem.state`: a SmarPod rebuilt from the geometry at every evaluation."""
    ps = self.parameters if params is None else params
    return ModelState.of(SmarPod(ps.geometry(theta), self.urdf), self.sensitivity)


@contextlib.contextmanager
def rebuilding() -> Iterator[None]:
    """Evaluate on rebuilt robots (the old path) inside the block."""
    new = cal.Problem.state
    cal.Problem.state = _rebuilt_state  # type: ignore[method-assign]
    try:
        yield
    finally:
        cal.Problem.state = new  # type: ignore[method-assign]


def results() -> list[dict[str, object]]:
    """Rows of the performance table: identify at 60 and 480 poses, D-optimal 60 of 2000."""
    import warnings

    warnings.simplefilter("ignore", CalibrationWarning)  # noise-free parts: variance-factor notes
    g = Geometry.nominal()
    nominal, true = SmarPod(g), SmarPod(syn.perturbed_geometry(g, seed=1))
    params = cal.ParameterSet.make(g)
    t = {}
    for n in (60, 480):
        m = cal.MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, n, 2), seed=3))
        for threads in (1, None):
            t[n, threads] = best_of(
                lambda m=m, k=threads: cal.identify(m, g, progress=False, blas_threads=k), repeat=3
            )
    cands = cal.pose_candidates(params, syn.random_poses(nominal, 2000, 7))
    with blas_threads(1):
        t_d = best_of(lambda: cal.d_optimal(cands, 60, progress=False), repeat=1)
    growth = t[480, 1] / t[60, 1]
    return [
        {"what": "`identify`, 60 poses, 42 parameters", "figure": fmt_time(t[60, 1]),
         "baseline": f"default BLAS thread pool {fmt_time(t[60, None])}",
         "ratio": f"{t[60, None] / t[60, 1]:.1f}x faster", "target": "", "ok": True},
        {"what": "`identify`, 480 poses, 42 parameters", "figure": fmt_time(t[480, 1]),
         "baseline": f"60 poses {fmt_time(t[60, 1])}", "ratio": f"{growth:.1f}x (growth)",
         "target": "<= 0.5 s, growth <= 10x", "ok": t[480, 1] <= 0.5 and growth <= 10},
        {"what": "D-optimal design, 60 of 2000 candidates", "figure": fmt_time(t_d), "baseline": "",
         "ratio": "", "target": "<= 2 s", "ok": t_d <= 2.0},
    ]


def main() -> None:
    g = Geometry.nominal()
    nominal = SmarPod(g)
    true = SmarPod(syn.perturbed_geometry(g, seed=1))
    params = cal.ParameterSet.make(g)
    P60 = syn.random_poses(nominal, 60, 1)

    print("== speed")
    t_build = best_of(lambda: SmarPod(g), repeat=5, number=5)
    print(f"SmarPod(geometry) rebuild: {fmt_time(t_build)}")
    ev = KinematicsEvaluator(g)
    th_true = deviation_vector(true.geometry)
    with blas_threads(1):
        t_old = best_of(lambda: Kinematics.of(SmarPod(with_deviation_vector(g, th_true))).dgm, 5, 5)
        t_new = best_of(lambda: ev.at(th_true).dgm, repeat=5, number=20)
    print(f"robot at theta, with its DGM solver: rebuilt {fmt_time(t_old)}, model copy "
          f"(KinematicsEvaluator.at) {fmt_time(t_new)} ({t_old / t_new:.1f}x)")
    theta0 = params.values()
    for n in (60, 480):
        m = cal.MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, n, 2), seed=3))
        prob = cal.Problem(m, params)
        with blas_threads(1):
            prob.evaluate(theta0)
            t_ev_new = best_of(lambda prob=prob: prob.evaluate(theta0), repeat=5)
            with rebuilding():
                t_ev_old = best_of(lambda prob=prob: prob.evaluate(theta0), repeat=5)
        print(f"one evaluation (residuals and Jacobian), {n} poses, 42 candidates: rebuilt robot "
              f"{fmt_time(t_ev_old)}, model copy {fmt_time(t_ev_new)} ({t_ev_old / t_ev_new:.2f}x)")
    data = {
        "poses (60)": cal.MeasurementSet(poses=syn.simulate_poses(true, P60, seed=2)),
        "interferometer (300)": cal.MeasurementSet(joint_displacements=syn.simulate_joint_displacements(
            true, *syn.interferometer_rows(P60), seed=3)),
        "ball bar (60)": cal.MeasurementSet(distances=syn.simulate_distances(
            true, P60, np.tile([0.0, 0.0, 5e-3], (60, 1)), np.tile([0.0, 0.0, -30e-3], (60, 1)), seed=4)),
    }
    theta = params.values()
    for name, m in data.items():
        prob = cal.Problem(m, params)
        prob.evaluate(theta)
        t_an = best_of(lambda prob=prob: prob.evaluate(theta), repeat=3)

        def fd(prob=prob) -> None:
            for c in range(len(theta)):
                for h in (1e-7, -1e-7):
                    t = theta.copy()
                    t[c] += h
                    prob.evaluate(t, jacobian=False)

        t_fd = best_of(fd, repeat=1)
        print(f"Jacobian, {name:<22}: analytic {fmt_time(t_an)}, finite differences {fmt_time(t_fd)} "
              f"({t_fd / t_an:.0f} x)")
    import warnings

    warnings.simplefilter("ignore", CalibrationWarning)  # noise-free parts: variance-factor notes
    times = {}
    for n in (60, 480):
        m = cal.MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, n, 2), seed=3))
        for threads in (1, None):  # the library's default (one BLAS thread), then the machine's pool
            times[n, threads] = best_of(
                lambda m=m, t=threads: cal.identify(m, g, progress=False, blas_threads=t), repeat=3
            )
        with rebuilding():
            t_old = best_of(lambda m=m: cal.identify(m, g, progress=False), repeat=3)
        print(f"identify, {n} poses, 42 candidates: {fmt_time(times[n, 1])} with one BLAS thread, "
              f"{fmt_time(times[n, None])} with the default pool ({times[n, None] / times[n, 1]:.1f}x); "
              f"old path (robot rebuilt per evaluation, one thread) {fmt_time(t_old)}")
    print(f"  growth 480 / 60 poses: {times[480, 1] / times[60, 1]:.1f}x (target <= 10x; 480 poses <= 0.5 s)")
    cands = cal.pose_candidates(params, syn.random_poses(nominal, 2000, 7))
    with blas_threads(1):
        t_d = best_of(lambda: cal.d_optimal(cands, 60, progress=False), repeat=1)
    print(f"D-optimal, 60 of 2000 candidates: {fmt_time(t_d)} (target <= 2 s)")

    print("\n== rank per measurement kind (60 random poses; 42 candidates)")
    for name, m in data.items():
        print(f"{name:<24} rank {cal.Problem(m, params).identifiability().rank}")
    both = data["poses (60)"].merged(data["interferometer (300)"])
    print(f"{'poses + interferometer':<24} rank {cal.Problem(both, params).identifiability().rank}")

    print("\n== validation on 200 fresh poses (exact readings): RMS position [um] / rotation [urad],")
    print(f"   each the RMS over {SEEDS} noise draws")
    design = cal.d_optimal(cands, 120, progress=False)
    val = syn.simulate_poses(true, syn.random_poses(true, 200, 99), noise=False)
    e0 = cal.pose_prediction_errors(nominal, val)
    print(f"nominal model: {e0.position_rms * 1e6:.2f} um / {e0.rotation_rms * 1e6:.0f} urad")
    print(f"{'campaign':<28}{'sigma_R [urad]':>15}{'position':>12}{'rotation':>12}"
          f"{'ratio pos':>11}{'ratio rot':>11}")
    for n in (30, 60, 120):
        for sr in (20e-6, 100e-6):
            for label, poses in (("random", syn.random_poses(nominal, n, 5)), ("D-optimal", design.poses(n))):
                ep, er = [], []
                for seed in range(SEEDS):
                    m = syn.simulate_poses(true, poses, 1e-6, sr, 1e-9, seed=6 + seed)
                    res = cal.identify(cal.MeasurementSet(poses=m), g, progress=False)
                    e = cal.pose_prediction_errors(res.robot(), val)
                    ep.append(e.position_rms**2)
                    er.append(e.rotation_rms**2)
                pos, rot = np.sqrt(np.mean(ep)), np.sqrt(np.mean(er))
                print(f"{label + f' {n} poses':<28}{sr * 1e6:>15.0f}{pos * 1e6:>12.3f}"
                      f"{rot * 1e6:>12.2f}{e0.position_rms / pos:>11.0f}{e0.rotation_rms / rot:>11.0f}")

    print("\n== interferometer campaign (q1 q2 q4 q5 q7 from home to 40 poses, 0.1 um)")
    rows = syn.interferometer_rows(syn.random_poses(nominal, 40, 8))
    m = syn.simulate_joint_displacements(true, *rows, seed=9)
    res = cal.identify(cal.MeasurementSet(joint_displacements=m), g, progress=False)
    vd = syn.simulate_joint_displacements(true, *syn.interferometer_rows(syn.random_poses(true, 100, 10)),
                                          noise=False)
    d0 = np.sqrt(np.mean(cal.displacement_prediction_errors(nominal, vd) ** 2))
    d1 = np.sqrt(np.mean(cal.displacement_prediction_errors(res.robot(), vd) ** 2))
    print(f"rank {res.identifiability.rank}; stage displacement RMS error nominal {d0 * 1e6:.2f} um, "
          f"calibrated {d1 * 1e6:.4f} um ({d0 / d1:.0f} x)")
    e = cal.pose_prediction_errors(res.robot(), val)
    print(f"its pose prediction (offsets and scales unobservable, held nominal): {e.summary()}")
    full = deviation_vector(true.geometry)
    print(f"(the true scales are up to {np.abs(full[[9, 10, 23, 24, 37, 38]]).max() * 100:.1f} %)")


def bench_campaign() -> None:
    """The bench campaign (module docstring): times and the floors reached."""
    import time
    import warnings

    from smarpod_pin.calibration.parameters import Placement
    from smarpod_pin.rotations import exp3

    warnings.simplefilter("ignore", CalibrationWarning)
    print("\n== bench campaign: tracker 25 deg / 50 mm off B, target 8 mm off P, sensor errors 1-3 um, "
          "2 % outliers of 0.5 mm")
    g = Geometry.nominal()
    true = SmarPod(syn.with_sensor_errors(syn.perturbed_geometry(g, seed=1), "poly:2+periodic:1.0", seed=3))
    ax = np.array([1.0, -2.0, 3.0]) / np.sqrt(14.0)
    X = Placement.of(exp3((np.radians(25.0) * ax)[None])[0], 50e-3 * np.array([0.6, -0.64, 0.48]))
    Y = Placement.of(exp3(np.radians([[3.0, -5.0, 10.0]]))[0], 8e-3 * np.array([0.48, 0.6, -0.64]))
    test = cal.MeasurementSet(poses=syn.simulate_poses(true, syn.random_poses(true, 300, 99), seed=98,
                                                       instrument=X, target=Y))
    print(f"{'rows':>6}{'step':>44}{'time':>12}{'rms [um]':>10}{'rms [urad]':>12}{'outliers':>10}")
    for n in (150, 480):
        clean = syn.simulate_poses(true, syn.random_poses(true, n, 2), seed=3, instrument=X, target=Y)
        data, rows = syn.with_outliers(clean, 0.02, 0.5e-3, seed=4)
        mset = cal.MeasurementSet(poses=data)
        steps = {
            "least squares, no sensor model": {},
            "huber, sensor model poly:2+periodic:1": {"loss": "huber", "sensor_model": "poly:2+periodic:1",
                                                       "sensor_selection": "none"},
            "huber, BIC over poly:3+periodic:1 (6 fits)": {"loss": "huber",
                                                           "sensor_model": "poly:3+periodic:1"},
            "huber, 5-fold CV over poly:2+periodic:1": {"loss": "huber", "sensor_model": "poly:2+periodic:1",
                                                         "sensor_selection": "cv"},
        }
        for label, kw in steps.items():
            t0 = time.perf_counter()
            res = cal.identify(mset, g, progress=False, **kw)
            t = time.perf_counter() - t0
            v = res.validate(test)["poses"].figures
            found = sorted(o.row for o in res.outliers)
            ok = "all" if found == rows.tolist() else f"{len(found)}/{len(rows)}" if kw else "-"
            print(f"{n:>6}{label:>44}{fmt_time(t):>12}{v['rms_translation_um']:>10.3f}"
                  f"{v['rms_rotation_urad']:>12.2f}{ok:>10}")
    print("(noise floor of the held-out rows: 1 um per coordinate, 20 urad per rotation component)")


if __name__ == "__main__":
    main()
    bench_campaign()
