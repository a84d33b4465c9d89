"""The engines a validation runs, and the third one: MuJoCo (``--engines screw,pinocchio,mujoco``).

The screw-theory solver and the Pinocchio model always run (the harness's candidate and
reference). MuJoCo, when asked for, solves the same samples with its own URDF parser and its
own rigid-body dynamics (:mod:`pkm_dyn.mujoco_model`, the optional extra ``pkm-dyn[mujoco]``);
every pair of engines is then compared channel by channel with :func:`~.compare.compare`:

* ``screw - pinocchio`` at the run's threshold (the harness's own comparison);
* ``screw - mujoco`` at the run's threshold (the screw side is the simplified one at the paper
  level);
* ``mujoco - pinocchio`` at the exact level's threshold always: both read the full description.

This module never imports ``mujoco`` itself; :func:`load_mujoco_model` imports the engine's
package and turns a missing extra into one line.
"""
from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from pkm_dyn.errors import PkmDynError

from .compare import Comparison, compare, format_table

KNOWN_ENGINES = ("screw", "pinocchio", "mujoco")
DEFAULT_ENGINES = ("screw", "pinocchio")


def parse_engines(text: str | None) -> tuple[str, ...]:
    """``"screw,pinocchio,mujoco"`` -> the engines, checked (one-line :class:`PkmDynError`)."""
    if text is None:
        return DEFAULT_ENGINES
    names = tuple(dict.fromkeys(name.strip().lower() for name in text.split(",") if name.strip()))
    unknown = [name for name in names if name not in KNOWN_ENGINES]
    if unknown:
        raise PkmDynError(f"--engines: unknown engine(s) {unknown}; known: {', '.join(KNOWN_ENGINES)}")
    missing = [name for name in DEFAULT_ENGINES if name not in names]
    if missing:
        raise PkmDynError(f"--engines {text}: the harness always runs screw and pinocchio (missing {', '.join(missing)}); "
                          "add mujoco for the third engine")
    return tuple(name for name in KNOWN_ENGINES if name in names)


def load_mujoco_model() -> ModuleType:
    """``pkm_dyn.mujoco_model``, or a one-line :class:`PkmDynError` when the extra is missing."""
    try:
        mujoco_model = importlib.import_module("pkm_dyn.mujoco_model")
    except ImportError as err:
        raise PkmDynError(f"--engines mujoco needs the optional MuJoCo engine: pip install 'pkm-dyn[mujoco]' ({err})") from err
    return mujoco_model


@dataclass(frozen=True)
class ThirdEngine:
    """MuJoCo's answer on the run's samples and its pairwise comparisons.

    Attributes:
        result: :class:`pkm_dyn.mujoco_model.MujocoResult`.
        pairs: ``"mujoco - pinocchio"`` and ``"screw - mujoco"`` -> :class:`~.compare.Comparison`.
        seconds: MuJoCo's solve time [s].
    """

    result: Any
    pairs: dict[str, Comparison]
    seconds: float

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.pairs.values())


def run_mujoco(mechanism, samples, reference, candidate, threshold_rel: float, exact_threshold_rel: float,
               indeterminate: tuple[str, ...], length_m: float, progress=None) -> ThirdEngine:
    """Solve ``samples`` with MuJoCo (``mechanism``: a description or a built
    ``pkm_dyn.mujoco_model.MujocoModel``) and compare it with the reference (Pinocchio) at
    ``exact_threshold_rel`` and the candidate (screw) at ``threshold_rel``."""
    mujoco_model = load_mujoco_model()
    start = time.perf_counter()
    result = mujoco_model.solve(mechanism, samples, progress=progress)
    seconds = time.perf_counter() - start
    pairs = {
        "mujoco - pinocchio": compare(reference.forces, result.forces, exact_threshold_rel, indeterminate, length_m),
        "screw - mujoco": compare(result.forces, candidate.forces, threshold_rel, indeterminate, length_m),
    }
    return ThirdEngine(result=result, pairs=pairs, seconds=seconds)


def pair_json(comparison: Comparison) -> dict:
    return {"threshold_rel": float(comparison.threshold_rel), "passed": bool(comparison.passed),
            "channels": {s.channel: s.as_json() for s in comparison.channels}}


def json_section(run) -> dict:
    """The ``residuals.json`` keys of the engines: ``engines``, ``pairs`` (every pair's
    per-channel statistics) and, with MuJoCo, ``mujoco`` (its soft-constraint answer, mass floor
    and residuals)."""
    third: ThirdEngine | None = getattr(run, "mujoco", None)
    doc: dict = {"engines": list(DEFAULT_ENGINES if third is None else KNOWN_ENGINES),
                 "pairs": {"screw - pinocchio": pair_json(run.comparison)}}
    if third is None:
        return doc
    doc["pairs"].update({name: pair_json(c) for name, c in third.pairs.items()})
    r = third.result
    doc["mujoco"] = {
        "passed": third.passed,
        "mass_floor_kg": r.mass_floor_kg,
        "floored_links": list(r.floored_bodies),
        "max_condition_number": r.max_condition_number,
        "max_residuals": {name: float(values.max()) for name, values in r.residuals.items() if values.size},
        "soft_constraints": r.soft.as_json() if r.soft is not None else None,
        "seconds": third.seconds,
    }
    return doc


def format_pairs(run) -> str:
    """The tables ``validate`` prints for MuJoCo's pairs and its soft-constraint answer."""
    third: ThirdEngine | None = getattr(run, "mujoco", None)
    if third is None:
        return ""
    blocks = []
    for name, comparison in third.pairs.items():
        blocks.append(f"\n{name} (threshold max|res|/peak < {comparison.threshold_rel:g}):\n{format_table(comparison)}")
    soft = third.result.soft
    if soft is not None:
        worst = max(soft.max_rel) if len(soft.max_rel) else 0.0
        blocks.append(
            f"\nMuJoCo's native soft constraints (mj_inverse, solref {soft.solref}, "
            f"solimp {soft.solimp}): F_a off the exact answer by up to {worst:.3g} of peak, "
            f"{max(soft.unactuated_residual) if soft.unactuated_residual.size else 0.0:.3g} N or N m demanded of "
            f"unactuated joints; its closures carry at most {soft.max_constraint_force:.2g} (exact: "
            f"{soft.max_exact_lambda:.4g} N) because its reference acceleration is met exactly (reported, not compared)")
    return "\n".join(blocks)


__all__ = ["KNOWN_ENGINES", "DEFAULT_ENGINES", "parse_engines", "load_mujoco_model", "ThirdEngine", "run_mujoco",
           "json_section", "format_pairs", "pair_json"]


def plot_soft_constraints(run):
    """MuJoCo's soft-constraint F_a (``mj_inverse``) against the exact F_a of the same engine,
    one panel per actuator, and the generalized force the soft answer demands of unactuated
    joints."""
    from matplotlib.figure import Figure

    r = run.mujoco.result
    soft = r.soft
    f = r.F_a.shape[1]
    fig = Figure(figsize=(4.2 * (f + 1) if f < 4 else 16, 3.4))
    axes = fig.subplots(1, f + 1, squeeze=False)[0]
    t = r.forces.time_s
    for k in range(f):
        ax = axes[k]
        ax.plot(t, r.F_a[:, k], color="0.2", lw=2.0, label="exact (KKT, MuJoCo M and bias)")
        ax.plot(t, soft.F_a[:, k], color="tab:purple", lw=1.2, ls="--", label="mj_inverse (soft constraints)")
        ax.set_title(f"F_a{k + 1} {r.forces.actuator_names[k]}: off by {soft.max_rel[k]:.2g} of peak", fontsize=9)
        ax.set_ylabel(f"[{r.forces.actuator_units[k]}]")
        ax.set_xlabel("time t [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[f].plot(t, soft.unactuated_residual, color="tab:purple")
    axes[f].set_title("max |qfrc_inverse| on unactuated joints", fontsize=9)
    axes[f].set_ylabel("[N or N m]")
    axes[f].set_xlabel("time t [s]")
    axes[f].grid(alpha=0.3)
    fig.suptitle(f"{run.description.name}: MuJoCo's native soft answer, solref {soft.solref}, solimp {soft.solimp}",
                 fontsize=10)
    fig.tight_layout()
    return fig
