r"""``pkm-dyn replay SPEC``: do the computed actuator forces drive the mechanism along the plan?

1. F_a along the description's trajectory by the Pinocchio model (the reference inverse
   dynamics), on a grid of spacing h/4 (h: the integration step).
2. From the trajectory's initial state, the closed-loop forward dynamics is integrated under
   those F_a: by Pinocchio (``constraintDynamics`` with Baumgarte stabilisation, classical RK4,
   :mod:`pkm_dyn.pinocchio_model.replay`) with step h and again with h/2, and, when asked for
   and installed, by MuJoCo (``mj_step``, its RK4, soft closures,
   :mod:`pkm_dyn.mujoco_model.replay`).
3. Reported against the plan at every step: the task drift ``max_k |x_k(t) - x_k,plan(t)|`` [m]
   and the closure drift ``max |closure row|`` [m, rad], with a plot.

The bound. RK4's global error after time T is about ``T h^4 |y^(5)| / 120`` (its local error
is ``h^5 y^(5) / 120`` per step of a motion y with bounded fifth derivative; T / h steps). With
``|y^(5)|`` the largest fifth derivative of the planned task coordinates (from the analytic
accelerations by third differences) and a safety factor :data:`BOUND_SAFETY` for the
mechanism's joint-space nonlinearity (the replay integrates q, not x):

    bound(t, h) = BOUND_SAFETY * t * max|x^(5)| * h^4 / 120     [m],

growing linearly with the time t integrated so far (each step adds at most one local error).

Flag. A replay is flagged when halving the step does not shrink the drift by at least
``2^(order - 1)`` (the observed order ``log2(drift(h) / drift(h/2))`` below ``order - 1``): drift
that grows faster than the integrator's order predicts is not integration error, it comes from
forces that do not reproduce the motion. Crossing the bound is a warning: the bound is an
estimate from the task motion (whose fifth derivative the joints need not share), met with a
factor ~70 on the TriMule but not on every mechanism (the 3-RPS and the shared-frame TriMule
cross it at h = 8 ms with a clean fourth order: their joint motion is rougher than the task's). Drift below :data:`DRIFT_FLOOR_M`
(round-off of coordinates of ~1 m over the steps) does not measure an order and is not flagged.
MuJoCo's soft closures drift by their own compliance whatever the step (its replay is reported
with its observed order, and its flag is expected); the exit status follows the Pinocchio replay.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pkm_dyn.description import Description, load_description
from pkm_dyn.errors import PkmDynError
from pkm_dyn.results import write_csv
from pkm_dyn.trajectory import TaskSamples, description_trajectory

from .engines import load_mujoco_model
from .progress import ProgressBar

#: Default integration step [s]: 500 RK4 steps over the 2 s trajectories; the TriMule's task
#: drift is then ~4e-9 m, and the inverse dynamics runs on 2001 samples.
DEFAULT_STEP_S = 4e-3
#: Safety factor on RK4's error estimate (the replay integrates the joints, not the task
#: coordinates, whose fifth derivatives differ): measured on the TriMule the drift stays below
#: 1/70 of the bound at the end (h = 4 ms: 5.7e-9 m against 4.3e-7 m).
BOUND_SAFETY = 10.0
#: Drift this small [m] is round-off (coordinates of ~1 m, ~1e3 steps): no order is measured.
DRIFT_FLOOR_M = 1e-12


@dataclass(frozen=True)
class EngineReplay:
    """One engine's replay at steps h and h/2.

    Attributes:
        engine, integrator, order: who integrated, how, and the order expected.
        time_s: step times at h (n,) [s]; task_drift_m, closure_drift: (n,) at h [m; m, rad].
        task_drift_half_m: max task drift at h/2 [m]; observed_order: log2 of the ratio.
        flags: reasons the replay is flagged (the drift does not follow the integrator's order).
        warnings: the task drift crossed the RK4 bound (with the order intact: the estimate is
            too optimistic for this mechanism).
        note: what stabilises or limits it.
    """

    engine: str
    integrator: str
    order: int
    time_s: np.ndarray
    task_drift_m: np.ndarray
    closure_drift: np.ndarray
    task_drift_half_m: float
    observed_order: float
    flags: tuple[str, ...]
    warnings: tuple[str, ...]
    note: str

    @property
    def max_task_drift_m(self) -> float:
        return float(np.max(self.task_drift_m))

    def as_json(self) -> dict:
        return {"engine": self.engine, "integrator": self.integrator, "order": self.order,
                "max_task_drift_m": self.max_task_drift_m, "max_closure_drift": float(np.max(self.closure_drift)),
                "max_task_drift_half_step_m": self.task_drift_half_m,
                # no order is measured when the drift at h/2 is exactly zero
                "observed_order": self.observed_order if np.isfinite(self.observed_order) else None,
                "flagged": bool(self.flags), "flags": list(self.flags), "warnings": list(self.warnings),
                "note": self.note}


@dataclass(frozen=True)
class ReplayRun:
    """A replay of a description: the step, the bound, each engine's drift."""

    description: Description
    step_s: float
    duration_s: float
    perturbation: float
    bound_m: float
    fifth_derivative: float
    replays: tuple[EngineReplay, ...]
    timings_s: dict[str, float]

    @property
    def reference(self) -> EngineReplay:
        return self.replays[0]

    @property
    def passed(self) -> bool:
        return not self.reference.flags


def fifth_derivative_bound(samples: TaskSamples) -> float:
    """max |x^(5)| of the planned task coordinates [m/s^5]: third differences of the analytic
    accelerations on the (uniform) sample grid."""
    dt = float(samples.time_s[1] - samples.time_s[0])
    third = np.diff(samples.acceleration, n=3, axis=0) / dt**3
    return float(np.max(np.abs(third))) if third.size else 0.0


def rk4_bound(time_s: np.ndarray | float, fifth: float, step_s: float) -> np.ndarray | float:
    """``BOUND_SAFETY * t * max|x^(5)| * h^4 / 120`` [m] at the times ``t`` [s] (module docstring)."""
    return BOUND_SAFETY * np.asarray(time_s) * fifth * step_s**4 / 120.0


def _flags(time_s: np.ndarray, drift: np.ndarray, drift_half: float, order: int, bound: np.ndarray | None,
           cause: str) -> tuple[tuple[str, ...], tuple[str, ...], float]:
    """(flags, warnings, observed order) of a replay (module docstring)."""
    worst = float(np.max(drift))
    observed = float(np.log2(worst / drift_half)) if drift_half > 0.0 and worst > 0.0 else float("inf")
    flags, warnings = [], []
    if worst > DRIFT_FLOOR_M and observed < order - 1:
        flags.append(f"halving the step shrinks the drift by 2^{observed:.2f}, not 2^{order}: the drift is not "
                     f"integration error ({cause})")
    if bound is not None:
        over = np.flatnonzero(drift > bound + DRIFT_FLOOR_M)  # round-off of the initial state is no drift
        if over.size:
            k = int(over[0])
            warnings.append(f"task drift {drift[k]:.3e} m exceeds the RK4 bound {bound[k]:.3e} m at t = {time_s[k]:.4g} s")
    return tuple(flags), tuple(warnings), observed


def run_replay(spec: str | Path, *, step_s: float = DEFAULT_STEP_S, duration_s: float | None = None,
               perturbation: float = 0.0, engines: tuple[str, ...] = ("pinocchio",),
               show_progress: bool = True) -> ReplayRun:
    """Replay ``spec``'s trajectory under its computed F_a scaled by ``1 + perturbation``."""
    from pkm_dyn import pinocchio_model
    from pkm_dyn.pinocchio_model import replay as pin_replay

    if not (np.isfinite(step_s) and step_s > 0.0):
        raise PkmDynError(f"--step {step_s!r}: the integration step must be a positive number of seconds")
    if not np.isfinite(perturbation):
        raise PkmDynError(f"--perturb {perturbation!r} is not a number")
    mujoco_model = load_mujoco_model() if "mujoco" in engines else None
    description = load_description(spec)
    trajectory = description_trajectory(description, duration_s=duration_s)
    T = float(trajectory.duration_s)
    steps = int(round(T / step_s))
    if steps < 2:
        raise PkmDynError(f"--step {step_s:g} s leaves fewer than 2 steps over the {T:g} s trajectory")
    h = T / steps  # an integer number of steps covers the trajectory
    grid = np.linspace(0.0, T, 4 * steps + 1)  # spacing h/4: the stages of RK4 at h/2
    samples = trajectory.evaluate(grid)
    clm = pinocchio_model.build_closed_loop_model(description)
    timings: dict[str, float] = {}
    start = time.perf_counter()
    inverse = pinocchio_model.solve(clm, samples, progress=ProgressBar("inverse dynamics", enabled=show_progress))
    timings["inverse_s"] = time.perf_counter() - start
    F_a = inverse.F_a * (1.0 + perturbation)
    fifth = fifth_derivative_bound(samples)
    bound = float(rk4_bound(T, fifth, h))
    plan_h, plan_half = samples.position[::4], samples.position[::2]

    start = time.perf_counter()
    coarse = pin_replay.replay(clm, inverse.q[0], inverse.v[0], grid[::2], F_a[::2],
                               progress=ProgressBar("replay, step h", enabled=show_progress))
    fine = pin_replay.replay(clm, inverse.q[0], inverse.v[0], grid, F_a,
                             progress=ProgressBar("replay, step h/2", enabled=show_progress))
    timings["pinocchio_replay_s"] = time.perf_counter() - start
    drift = np.max(np.abs(coarse.task_m - plan_h), axis=1)
    drift_half = float(np.max(np.abs(fine.task_m - plan_half)))
    flags, warnings, observed = _flags(coarse.time_s, drift, drift_half, pin_replay.ORDER, rk4_bound(coarse.time_s - grid[0], fifth, h),
                             "the forces do not reproduce the motion")
    replays = [EngineReplay(
        engine="pinocchio", integrator="classical RK4 on pin.constraintDynamics", order=pin_replay.ORDER,
        time_s=coarse.time_s, task_drift_m=drift, closure_drift=coarse.closure_error, task_drift_half_m=drift_half,
        observed_order=observed, flags=flags, warnings=warnings,
        note=f"Baumgarte stabilisation Kp = {pin_replay.BAUMGARTE_OMEGA**2:g} 1/s^2, Kd = {2 * pin_replay.BAUMGARTE_OMEGA:g} 1/s "
             f"(w = {pin_replay.BAUMGARTE_OMEGA:g} rad/s, critically damped); proximal mu {pin_replay.PROXIMAL_MU:g}")]
    if mujoco_model is not None:
        from pkm_dyn.mujoco_model import replay as mj_replay

        start = time.perf_counter()
        first = trajectory.evaluate(grid[:1])
        mc = mj_replay.replay(description, first, grid[::2], F_a[::2])
        mf = mj_replay.replay(description, first, grid, F_a)
        timings["mujoco_replay_s"] = time.perf_counter() - start
        mdrift = np.max(np.abs(mc.task_m - plan_h), axis=1)
        mflags, mwarnings, mobserved = _flags(mc.time_s, mdrift, float(np.max(np.abs(mf.task_m - plan_half))), mj_replay.ORDER, None,
                                   "MuJoCo's soft closures yield by their compliance")
        replays.append(EngineReplay(
            engine="mujoco", integrator=f"MuJoCo {mj_replay.INTEGRATOR}, ctrl at the step midpoint", order=mj_replay.ORDER,
            time_s=mc.time_s, task_drift_m=mdrift, closure_drift=mc.closure_error,
            task_drift_half_m=float(np.max(np.abs(mf.task_m - plan_half))), observed_order=mobserved, flags=mflags, warnings=mwarnings,
            note=f"soft closures, solref {mc.solref}: their compliance, not the step, sets this drift"))
    return ReplayRun(description=description, step_s=h, duration_s=T, perturbation=perturbation, bound_m=bound,
                     fifth_derivative=fifth, replays=tuple(replays), timings_s=timings)


def plot_replay(run: ReplayRun):
    """Task drift (with the RK4 bound) and closure drift versus time, log scale, per engine."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.0))
    ax_task, ax_closure = fig.subplots(1, 2)
    colours = {"pinocchio": "0.15", "mujoco": "tab:green"}
    for r in run.replays:
        ax_task.semilogy(r.time_s, np.maximum(r.task_drift_m, 1e-17), color=colours.get(r.engine), label=f"{r.engine} ({r.integrator})")
        ax_closure.semilogy(r.time_s, np.maximum(r.closure_drift, 1e-17), color=colours.get(r.engine), label=r.engine)
    t = run.reference.time_s
    ax_task.semilogy(t[1:], rk4_bound(t[1:] - t[0], run.fifth_derivative, run.step_s), color="tab:red", ls=":",
                     label=f"RK4 bound (linear in t), {run.bound_m:.2e} m at the end")
    ax_task.set_title(f"task drift |x - x_plan|, h = {run.step_s:g} s", fontsize=10)
    ax_task.set_ylabel("max_k |x_k - x_k,plan| [m]")
    ax_closure.set_title("closure drift", fontsize=10)
    ax_closure.set_ylabel("max |closure row| [m, rad]")
    for ax in (ax_task, ax_closure):
        ax.set_xlabel("time t [s]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    extra = f", F_a x (1 + {run.perturbation:g})" if run.perturbation else ""
    fig.suptitle(f"{run.description.name}: forward replay under the computed F_a{extra}", fontsize=11)
    fig.tight_layout()
    return fig


def replay_json(run: ReplayRun) -> dict:
    return {"mechanism": run.description.name, "description": run.description.sidecar_path, "step_s": run.step_s,
            "duration_s": run.duration_s, "perturbation": run.perturbation, "task_drift_bound_m": run.bound_m,
            "bound": f"{BOUND_SAFETY:g} * t * max|x^(5)| * h^4 / 120 (RK4 global error after time t, safety "
                     f"{BOUND_SAFETY:g}); task_drift_bound_m is its value at the end",
            "max_fifth_derivative_m_s5": run.fifth_derivative, "passed": run.passed,
            "engines": [r.as_json() for r in run.replays], "timings_s": run.timings_s}


def write_replay_report(run: ReplayRun, out_dir: Path, argv: list[str] | None = None) -> dict[str, Path]:
    """Write ``replay.json``, ``replay.png``, ``replay.csv`` and the ``run.json`` marker into a
    temporary folder beside ``out_dir`` and rename it into place when complete, as the
    validation report does (:mod:`.report`: an existing ``out_dir`` must be empty or a pkm-dyn
    report; strict JSON, no partial report)."""
    from pkm_dyn import __version__

    from . import report

    out = Path(out_dir)
    report.check_out_folder(out)
    document = report.strict_json(replay_json(run), out / "replay.json")
    marker = report.strict_json({"tool": "pkm-dyn", "report_format": 1, "kind": "replay", "version": __version__,
                                 "command": ["pkm-dyn", *argv] if argv is not None else None,
                                 "timings_s": {k: float(v) for k, v in run.timings_s.items()}}, out / report.MARKER)

    def write(folder: Path) -> dict[str, Path]:
        (folder / "replay.json").write_text(document)
        plot_replay(run).savefig(folder / "replay.png", dpi=110)
        columns = {"time [s]": run.reference.time_s}
        for r in run.replays:
            if r.time_s.shape == run.reference.time_s.shape:
                columns[f"{r.engine} task drift [m]"] = r.task_drift_m
                columns[f"{r.engine} closure drift [m or rad]"] = r.closure_drift
        write_csv(folder / "replay.csv", columns)
        (folder / report.MARKER).write_text(marker)
        return {name: folder / name for name in ("replay.json", "replay.png", "replay.csv", report.MARKER)}

    return report.publish_report(out, write)


def run_cli_replay(args: argparse.Namespace) -> int:
    """``pkm-dyn replay``: 0 when the Pinocchio replay is not flagged (its drift follows the
    integrator's order), else 1."""
    from .engines import parse_engines
    from .report import check_out_folder

    check_out_folder(Path(args.out))  # a bad --out fails before anything is solved
    engines = ("pinocchio",)
    if args.engines is not None:
        names = parse_engines("screw,pinocchio," + args.engines)
        engines = tuple(name for name in names if name != "screw")
    run = run_replay(args.spec, step_s=args.step, duration_s=args.duration, perturbation=args.perturb,
                     engines=engines, show_progress=not args.quiet)
    print(f"{run.description.name}: replay over {run.duration_s:g} s, step h = {run.step_s:g} s"
          + (f", F_a x (1 + {run.perturbation:g})" if run.perturbation else ""))
    print(f"RK4 task-drift bound {run.bound_m:.3e} m at the end ({BOUND_SAFETY:g} t max|x^(5)| h^4 / 120, "
          f"max|x^(5)| = {run.fifth_derivative:.3g} m/s^5)")
    for r in run.replays:
        print(f"  {r.engine:<10} max task drift {r.max_task_drift_m:.3e} m, closure drift {np.max(r.closure_drift):.3e}, "
              f"at h/2 {r.task_drift_half_m:.3e} m (observed order {r.observed_order:.2f}, expected {r.order})"
              + ("" if not r.flags else "  FLAGGED: " + "; ".join(r.flags))
              + ("" if not r.warnings else "  warning: " + "; ".join(r.warnings)))
        print(f"             {r.note}")
    paths = write_replay_report(run, Path(args.out), getattr(args, "argv", None))
    print(f"\n{'PASS' if run.passed else 'FLAGGED'}; report in {paths['replay.json'].parent}")
    sys.stdout.flush()
    return 0 if run.passed else 1


__all__ = ["DEFAULT_STEP_S", "BOUND_SAFETY", "DRIFT_FLOOR_M", "EngineReplay", "ReplayRun", "run_replay", "rk4_bound",
           "fifth_derivative_bound", "plot_replay", "replay_json", "write_replay_report", "run_cli_replay"]
