"""Joint reactions of one solver against another's: the second channel group of ``validate``.

Each joint's reaction is compared on all six components in K (not on magnitudes, which would
hide a wrong direction). Per joint: ``force_rel = max_t max_xyz |df| / peak |f|`` and
``moment_rel = max_t max_xyz |dm| / peak |m|`` (peaks of the reference's magnitudes), each peak
floored like the force channels' (:data:`~.compare.PEAK_FLOOR_FRACTION` of the largest force
peak, moments via the mechanism's length): a moment that is zero by construction (an S joint's)
would otherwise divide round-off by round-off. The joint's residual is the larger of the two.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkm_dyn.joint_reactions import JointReactions

from .compare import PEAK_FLOOR_FRACTION


@dataclass(frozen=True)
class ReactionStats:
    """One joint's reaction residual (candidate - reference), components in K.

    Attributes:
        joint, kind: the joint and its kind (revolute, prismatic, spherical, weld).
        peak_force_N, peak_moment_N_m: max over time of the reference's |f| [N] and |m| [N m]
            (moment about the joint origin).
        max_force_N, max_moment_N_m: max over time and components of |residual| [N], [N m].
        force_rel, moment_rel: those over the (floored) peaks; max_rel the larger.
        passed: max_rel < threshold (or not compared); compared: False where the reference or the
            candidate flags the reaction as depending on a redundant closure's modelling choice.
    """

    joint: str
    kind: str
    peak_force_N: float
    peak_moment_N_m: float
    max_force_N: float
    max_moment_N_m: float
    force_rel: float
    moment_rel: float
    max_rel: float
    passed: bool
    compared: bool

    def as_json(self) -> dict:
        return {"kind": self.kind, "peak_force_N": self.peak_force_N, "peak_moment_N_m": self.peak_moment_N_m,
                "max_abs_force_N": self.max_force_N, "max_abs_moment_N_m": self.max_moment_N_m,
                "force_rel": self.force_rel, "moment_rel": self.moment_rel, "max_rel": self.max_rel,
                "passed": self.passed, "compared": self.compared}


@dataclass(frozen=True)
class ReactionComparison:
    """Every joint's statistics, the residual (N, J, 6) in K, and whether both solvers flag the
    same reactions as indeterminate."""

    joints: tuple[ReactionStats, ...]
    residual_K: np.ndarray
    threshold_rel: float
    indeterminate_reference: tuple[str, ...]
    indeterminate_candidate: tuple[str, ...]
    skipped: tuple[str, ...] = ()

    @property
    def flags_agree(self) -> bool:
        return set(self.indeterminate_reference) == set(self.indeterminate_candidate)

    @property
    def passed(self) -> bool:
        return self.flags_agree and all(s.passed for s in self.joints)

    @property
    def worst(self) -> ReactionStats | None:
        compared = [s for s in self.joints if s.compared]
        return max(compared, key=lambda s: s.max_rel) if compared else None

    def as_json(self) -> dict:
        return {"passed": self.passed, "threshold_rel": self.threshold_rel, "components": "K",
                "joints": {s.joint: s.as_json() for s in self.joints},
                "indeterminate": {"pinocchio": list(self.indeterminate_reference),
                                  "screw": list(self.indeterminate_candidate), "agree": self.flags_agree},
                "not_compared_missing": list(self.skipped)}


def _norm(vectors: np.ndarray) -> np.ndarray:
    """2-norm over the last axis, scaled by the largest entry first: loads near 1e300 N are
    finite, their squares are not."""
    scale = np.abs(vectors).max(axis=-1, keepdims=True)
    safe = np.where(scale > 0.0, scale, 1.0)
    return scale[..., 0] * np.linalg.norm(vectors / safe, axis=-1)


def compare_reactions(reference: JointReactions, candidate: JointReactions, threshold_rel: float,
                      length_scale_m: float = 1.0) -> ReactionComparison:
    """Compare the joints both records hold (same name and kind), in the reference's order."""
    if reference.time_s.shape != candidate.time_s.shape:
        raise ValueError("the two reaction records are not on the same samples")
    kinds = {rj.name: rj.kind for rj in candidate.joints}
    common = [j for j, rj in enumerate(reference.joints) if kinds.get(rj.name) == rj.kind]
    skipped = tuple(rj.name for j, rj in enumerate(reference.joints) if j not in common)
    ref = reference.wrench_K[:, common]
    cand = candidate.wrench_K[:, [candidate.index(reference.joints[j].name) for j in common]]
    residual = cand - ref
    peak_f = _norm(ref[..., :3]).max(axis=0, initial=0.0)
    peak_m = _norm(ref[..., 3:]).max(axis=0, initial=0.0)
    largest_f = float(peak_f.max(initial=0.0))
    floor_f = PEAK_FLOOR_FRACTION * max(largest_f, float(peak_m.max(initial=0.0)) / length_scale_m)
    floor_m = PEAK_FLOOR_FRACTION * max(largest_f * length_scale_m, float(peak_m.max(initial=0.0)))
    flagged = set(reference.indeterminate) | set(candidate.indeterminate)
    stats = []
    for k, j in enumerate(common):
        rj = reference.joints[j]
        scale_f = max(float(peak_f[k]), floor_f) or 1.0  # nothing loads the mechanism: absolute residual
        scale_m = max(float(peak_m[k]), floor_m) or 1.0
        max_f = float(np.abs(residual[:, k, :3]).max(initial=0.0))
        max_m = float(np.abs(residual[:, k, 3:]).max(initial=0.0))
        force_rel, moment_rel = max_f / scale_f, max_m / scale_m
        worst = max(force_rel, moment_rel)
        worst = worst if np.isfinite(worst) else float("inf")
        compared = rj.name not in flagged
        stats.append(ReactionStats(rj.name, rj.kind, float(peak_f[k]), float(peak_m[k]), max_f, max_m, force_rel,
                                   moment_rel, worst, bool(worst < threshold_rel) or not compared, compared))
    return ReactionComparison(joints=tuple(stats), residual_K=residual, threshold_rel=threshold_rel,
                              indeterminate_reference=tuple(reference.indeterminate),
                              indeterminate_candidate=tuple(candidate.indeterminate), skipped=skipped)


def format_reaction_table(comparison: ReactionComparison) -> str:
    """The joint-reaction table ``pkm-dyn validate`` prints (magnitudes for reading; the
    residuals are over the six components in K)."""
    header = (f"{'joint':<12} {'kind':<9} {'peak|f| N':>11} {'peak|m| Nm':>11} {'max|df| N':>11} "
              f"{'max|dm| Nm':>11} {'max rel':>10} {'pass':>5}")
    rows = [header, "-" * len(header)]
    for s in comparison.joints:
        mark = ("yes" if s.passed else "NO") if s.compared else "n/a"
        rows.append(f"{s.joint[:12]:<12} {s.kind:<9} {s.peak_force_N:11.5g} {s.peak_moment_N_m:11.5g} "
                    f"{s.max_force_N:11.3e} {s.max_moment_N_m:11.3e} {s.max_rel:10.3e} {mark:>5}")
    skipped = [s.joint for s in comparison.joints if not s.compared]
    if skipped:
        rows.append(f"n/a: {', '.join(skipped)} depend on the redundant closures' modelling choice (not compared)")
    if not comparison.flags_agree:
        rows.append(f"FLAGS DIFFER: Pinocchio flags {list(comparison.indeterminate_reference)}, "
                    f"screw flags {list(comparison.indeterminate_candidate)}")
    if comparison.skipped:
        rows.append(f"not in both models (not compared): {', '.join(comparison.skipped)}")
    return "\n".join(rows)


__all__ = ["ReactionStats", "ReactionComparison", "compare_reactions", "format_reaction_table"]
