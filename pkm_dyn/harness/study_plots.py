"""Figures of the paper-level sensitivity study (:mod:`.study`): the share of each
simplification against the trajectory duration T and against the S-joint mass ratio.

Built on ``matplotlib.figure.Figure`` (no pyplot state), like :mod:`.plots`."""
from __future__ import annotations

from matplotlib.figure import Figure

from .study import STUDY_ROWS, SensitivityStudy, StudyPoint

#: legend text and line style of each ablation row
ROW_STYLE = {
    "neglect_s_joint_bodies alone": ("S-joint bodies massless", "tab:red", "o"),
    "neglect_armature alone": ("screw drive (armature) neglected", "tab:blue", "s"),
    "diagonal_active_inertia alone": ("active-limb inertia diagonal", "tab:green", "^"),
    "all (paper)": ("all three (the paper's model)", "0.2", "D"),
}
GROUPS = (("F_a", "actuation forces F_a"), ("F_c", "constraint forces F_c"))


def _panels(points: tuple[StudyPoint, ...], x: list[float], xlabel: str, title: str, threshold_rel: float,
            log_x: bool) -> Figure:
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (group, name) in zip(axes, GROUPS):
        for row in STUDY_ROWS:
            label, color, marker = ROW_STYLE[row]
            y = [100.0 * p.shares[row].get(group, 0.0) for p in points]
            ax.plot(x, y, color=color, marker=marker, lw=1.4, label=label)
        ax.axhline(100.0 * threshold_rel, color="tab:red", ls=":", lw=1.0, label=f"pass bound {100 * threshold_rel:g} %")
        if log_x:
            ax.set_xscale("log", base=2)
            ax.set_xticks(x, [f"{v:g}" for v in x])
        ax.set_xlabel(xlabel)
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("worst max |residual| / peak [%]")
    axes[1].legend(fontsize=8, loc="best")
    fig.suptitle(title, fontsize=11)
    return fig


def plot_study_duration(study: SensitivityStudy, name: str = "TriMule", threshold_rel: float = 5e-2) -> Figure:
    """Each simplification's worst share of F_a and of F_c against the duration T [s]."""
    ratio = study.durations[0].mass_ratio if study.durations else float("nan")
    return _panels(study.durations, [p.duration_s for p in study.durations], "trajectory duration T [s]",
                   f"{name}: share of each simplification against T (S-joint mass ratio {ratio:.3f})", threshold_rel, True)


def plot_study_mass_ratio(study: SensitivityStudy, name: str = "TriMule", threshold_rel: float = 5e-2) -> Figure:
    """Each simplification's worst share against the S-joint mass ratio (three S joints' bodies
    over the platform mass) at the study's base duration."""
    return _panels(study.mass_ratios, [p.mass_ratio for p in study.mass_ratios],
                   "S-joint mass ratio: S-joint bodies / platform mass [-]",
                   f"{name}: share of each simplification against the S-joint mass (T = {study.base_duration_s:g} s)",
                   threshold_rel, False)
