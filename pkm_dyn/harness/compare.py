"""Residual statistics of one solver's forces against another's, channel by channel."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pkm_dyn.results import ForceSeries

#: A channel is scaled by its own peak, but never by less than this fraction of the largest peak
#: of all channels (moments and forces made comparable by the mechanism's length scale): a
#: constraint moment that is zero by symmetry, or on a trajectory at rest, would otherwise divide
#: round-off by round-off. 1e-6 keeps the exact level's 1e-8 threshold at ~1e-14 of the largest
#: load, still far above double-precision round-off (~1e-16 of it).
PEAK_FLOOR_FRACTION = 1e-6


def _in_unit(value: float, unit_from: str, unit_to: str, length_m: float) -> float:
    """Convert a peak between N and N m with the mechanism's characteristic length [m]."""
    if unit_from == unit_to:
        return value
    return value * length_m if unit_to == "N m" else value / length_m


@dataclass(frozen=True)
class ChannelStats:
    """Residual of one force channel (candidate - reference) over the trajectory.

    Attributes:
        channel: "F_a1" ... "F_c1" ...; name: the actuated or virtual joint; unit: "N" or "N m".
        peak: max |reference| [unit]; max_abs, rms: of the residual [unit];
        max_rel: max_abs / scale, where scale = peak, floored at a fraction of the largest peak (see
        PEAK_FLOOR_FRACTION) [unit]; passed: max_rel < threshold_rel; compared: False for a channel
        that the reference reports statically indeterminate (its statistics are shown, but no
        value of it is right or wrong, so it cannot fail).
    """

    channel: str
    name: str
    unit: str
    peak: float
    max_abs: float
    rms: float
    max_rel: float
    scale: float
    passed: bool
    compared: bool = True

    def as_json(self) -> dict:
        return {"name": self.name, "unit": self.unit, "peak": self.peak, "max_abs": self.max_abs, "rms": self.rms,
                "max_rel": self.max_rel, "scale": self.scale, "passed": self.passed, "compared": self.compared}


@dataclass(frozen=True)
class Comparison:
    """Every channel's statistics and the residual time series (N, 6).

    ``indeterminacy_disagreement``: None when both solvers name the same statically
    indeterminate F_c channels, else the sentence saying how they differ (the verdict fails:
    a solver that misses an indeterminacy would compare a choice, not a force)."""

    channels: tuple[ChannelStats, ...]
    residual: np.ndarray
    threshold_rel: float
    indeterminacy_disagreement: str | None = None

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.channels) and self.indeterminacy_disagreement is None

    @property
    def worst(self) -> ChannelStats:
        """The compared channel with the largest max_rel."""
        return max((c for c in self.channels if c.compared), key=lambda c: c.max_rel)


def channel_labels(forces: ForceSeries) -> list[tuple[str, str, str]]:
    """(channel, joint name, unit) in the order of the stacked (F_a, F_c) columns."""
    labels = [(f"F_a{k + 1}", n, u) for k, (n, u) in enumerate(zip(forces.actuator_names, forces.actuator_units))]
    labels += [(f"F_c{k + 1}", n, u) for k, (n, u) in enumerate(zip(forces.constraint_names, forces.constraint_units))]
    return labels


def stacked(forces: ForceSeries) -> np.ndarray:
    return np.hstack([forces.F_a, forces.F_c])


def compare(reference: ForceSeries, candidate: ForceSeries, threshold_rel: float,
            indeterminate: tuple[str, ...] = (), length_scale_m: float = 1.0,
            candidate_indeterminate: tuple[str, ...] | None = None) -> Comparison:
    """Compare ``candidate`` with ``reference`` on the same samples and channels.

    ``indeterminate``: joint names of constraint channels that the reference reports statically
    indeterminate; ``candidate_indeterminate``: those the candidate's own analysis names (None:
    not stated, taken as the reference's). The channels either names are not compared
    (``compared=False``); when the two lists differ the comparison fails
    (``indeterminacy_disagreement``). ``length_scale_m``: the mechanism's size [m], converting
    force peaks into moment scales for the peak floor."""
    if reference.time_s.shape != candidate.time_s.shape or not np.allclose(reference.time_s, candidate.time_s, rtol=0, atol=1e-12):
        raise ValueError("the two force series are not on the same samples")
    labels = channel_labels(reference)
    if labels != channel_labels(candidate):
        raise ValueError(f"channels differ: {labels} vs {channel_labels(candidate)}")
    stated = tuple(indeterminate) if candidate_indeterminate is None else tuple(candidate_indeterminate)
    disagreement = None
    if set(stated) != set(indeterminate):
        disagreement = (f"the solvers disagree on which F_c channels are statically indeterminate: {candidate.solver} "
                        f"names {sorted(stated) or 'none'}, {reference.solver} {sorted(indeterminate) or 'none'}")
    skipped = set(indeterminate) | set(stated)
    ref, cand = stacked(reference), stacked(candidate)
    residual = cand - ref
    peaks = np.abs(ref).max(axis=0) if ref.size else np.zeros(0)
    if not (np.isfinite(length_scale_m) and length_scale_m > 0.0):
        raise ValueError(f"length_scale_m must be positive, got {length_scale_m}")
    stats = []
    for k, (channel, name, unit) in enumerate(labels):
        largest = max((_in_unit(float(peaks[j]), u, unit, length_scale_m) for j, (_, _, u) in enumerate(labels)), default=0.0)
        scale = max(float(peaks[k]), PEAK_FLOOR_FRACTION * largest)
        scale = scale if scale > 0.0 else 1.0  # nothing moves and nothing weighs: absolute residual
        max_abs = float(np.abs(residual[:, k]).max())
        # scaled by max_abs before squaring: forces near 1e300 are finite, their squares are not
        rms = max_abs * float(np.sqrt(np.mean((residual[:, k] / max_abs) ** 2))) if max_abs > 0.0 else 0.0
        max_rel = max_abs / scale
        if not np.isfinite(max_rel):
            max_rel = float("inf")
        compared = not (channel.startswith("F_c") and name in skipped)
        stats.append(ChannelStats(channel, name, unit, float(peaks[k]), max_abs, rms, float(max_rel), float(scale),
                                  bool(max_rel < threshold_rel) or not compared, compared))
    return Comparison(channels=tuple(stats), residual=residual, threshold_rel=threshold_rel,
                      indeterminacy_disagreement=disagreement)


def format_table(comparison: Comparison) -> str:
    """The table ``pkm-dyn validate`` prints."""
    header = f"{'channel':<8} {'joint':<10} {'unit':<4} {'peak':>12} {'max |res|':>12} {'RMS':>12} {'max|res|/peak':>14} {'pass':>5}"
    rows = [header, "-" * len(header)]
    for c in comparison.channels:
        rows.append(f"{c.channel:<8} {c.name[:10]:<10} {c.unit:<4} {c.peak:12.5g} {c.max_abs:12.3e} {c.rms:12.3e} "
                    f"{c.max_rel:14.3e} {('yes' if c.passed else 'NO') if c.compared else 'n/a':>5}")
    skipped = [c.channel for c in comparison.channels if not c.compared]
    if skipped:
        rows.append(f"n/a: {', '.join(skipped)} statically indeterminate in this model (the values depend on "
                    "a modelling choice: body_owners for the screw solver, the minimum-norm closure forces for "
                    "Pinocchio; not compared)")
    if comparison.indeterminacy_disagreement:
        rows.append(f"FAIL: {comparison.indeterminacy_disagreement}")
    return "\n".join(rows)
