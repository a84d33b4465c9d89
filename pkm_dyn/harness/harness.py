"""Run both solvers on the same trajectory samples and compare them (the paper's Fig. 3 check).

Two levels (docs/method.md, "What the paper's comparison means here"):

- ``exact``: both solvers read the same description; every channel must agree to round-off.
- ``paper``: the screw solver under the paper's simplifications (massless S joints, no
  lead-screw inertia, diagonal active-limb inertias) against the Pinocchio model of a description
  that keeps everything (default ``urdf/trimule/trimule_full.yaml``); the residuals are small but
  real, and an ablation applies each simplification alone.

The Pinocchio model is the reference (it plays the commercial package's role); residual =
screw - Pinocchio.
"""
from __future__ import annotations

import argparse
import sys
import time
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pkm_dyn.description import Description, link_placements, load_description
from pkm_dyn.errors import DescriptionError, OptionError, PkmDynError, TrajectoryError
from pkm_dyn.trajectory import (DEFAULT_SAMPLES, FileTrajectory, TaskSamples, TaskTrajectory, description_samples,
                                read_trajectory, sample)
from pkm_dyn.trajectory.spec import FIXED_DURATION_TYPES

from .compare import Comparison, compare, format_table
from .compare_reactions import ReactionComparison, compare_reactions, format_reaction_table
from .engines import DEFAULT_ENGINES, format_pairs, load_mujoco_model, parse_engines, run_mujoco
from .limits import check_duration, check_samples
from .progress import ProgressBar

if TYPE_CHECKING:
    from pkm_dyn.pinocchio_model import PinocchioResult
    from pkm_dyn.screw import ScrewResult
    from .figure_workers import FigureWorkers

#: Exact level: every channel's max |residual| / peak must stay below this. Both solvers do the
#: same physics in double precision; the screw side solves 6x6 systems with J_i and W and the
#: Pinocchio side a (nv + rows) KKT system, so round-off is amplified by their condition numbers
#: (measured 5-31 over the shipped descriptions, reported as max_condition_number in
#: residuals.json) on top of ~1e-16 relative arithmetic and the Newton tolerances (1e-12 m
#: closure): round-off stays below ~1e-13 of peak, so 1e-8 leaves five orders of margin and
#: still fails any modelling error (a 0.1 % change of the platform mass moves F_a by ~1e-4 of its
#: peak). Both solvers refuse poses past a condition number of 1e8; between ~1e6 and that bound
#: a comparison can fail on round-off alone, which the reported condition numbers show.
EXACT_THRESHOLD_REL = 1e-8
#: Paper level: pass when the simplified screw model stays within 5 % of each channel's peak.
#: The paper calls its residuals against the commercial model "rather small" without a number;
#: 5 % is the accuracy usually asked of a dynamic model for motor sizing, and the ablation shows
#: which neglected term takes how much of it.
PAPER_THRESHOLD_REL = 5e-2

#: The description each level runs when none is given: shipped descriptions by name
#: (``pkm-dyn list``), found inside the installed package wherever pkm-dyn runs.
DEFAULT_SPECS = {"exact": "trimule", "paper": "trimule_full"}
THRESHOLDS = {"exact": EXACT_THRESHOLD_REL, "paper": PAPER_THRESHOLD_REL}


def default_spec(level: str) -> str:
    """The name of the shipped description ``level`` runs by default."""
    if level not in DEFAULT_SPECS:
        raise PkmDynError(f"unknown level {level!r} (use 'exact' or 'paper')")
    return DEFAULT_SPECS[level]


@dataclass(frozen=True)
class AblationRow:
    """The screw solver with one set of simplifications against the full reference."""

    label: str
    assumptions: dict[str, bool]
    comparison: Comparison


@dataclass(frozen=True)
class ValidationRun:
    """Everything one validation produced."""

    level: str
    description: Description
    screw_description: Description
    samples: TaskSamples
    reference: "PinocchioResult"
    candidate: "ScrewResult"
    comparison: Comparison
    ablation: tuple[AblationRow, ...]
    timings_s: dict[str, float]
    #: the joint reactions compared (second channel group); None when a solver gave none
    reactions: ReactionComparison | None = None
    #: the third engine (``--engines ...,mujoco``): :class:`~.engines.ThirdEngine`, else None
    mujoco: "ThirdEngine | None" = None
    #: the paper-level sensitivity study (:mod:`.study`), when one was run with this validation
    study: object | None = None

    @property
    def passed(self) -> bool:
        return (self.comparison.passed and (self.reactions is None or self.reactions.passed)
                and (self.mujoco is None or self.mujoco.passed))

    def assumptions(self) -> list[str]:
        """The modelling assumptions to state wherever results are shown."""
        lines = list(self.description.notes)
        t = self.samples.time_s
        lines.append(f"trajectory as run: {self.samples.description}; {self.samples.count} samples, "
                     f"t = {t[0]:g} to {t[-1]:g} s")
        lines += [f"warning: {w}" for w in self.samples.warnings]
        if self.level == "paper":
            lines.append("screw solver under the paper's simplifications: S-joint bodies massless, lead-screw/rotor "
                         "inertia neglected, active-limb inertias diagonal; the Pinocchio reference keeps them all")
        lines.append("residual = screw-theory solver - Pinocchio closed-loop model (the reference)")
        return lines


def mechanism_length_m(description: Description) -> float:
    """The mechanism's size [m]: the largest distance from the reference point A to any link
    frame at home (it converts force peaks into moment scales when residuals are normalised)."""
    placements = link_placements(description.base_link, description.joints, description.home)
    A = placements[description.reference_frame][:3, 3]
    size = max(float(np.linalg.norm(T[:3, 3] - A)) for T in placements.values())
    return size if size > 0.0 else 1.0


def _as_description(spec: str | Path | Description) -> Description:
    return spec if isinstance(spec, Description) else load_description(spec)


def task_samples(description: Description, trajectory: TaskSamples | TaskTrajectory | None = None, *,
                 duration_s: float | None = None, samples: int | None = None) -> TaskSamples:
    """The samples a validation runs: ``trajectory`` as given (TaskSamples), a trajectory object
    sampled at ``samples`` evenly spaced times (default the sidecar's count), or, for None, the
    description's own trajectory (``duration_s`` and ``samples`` override the sidecar's).
    Raises :class:`TrajectoryError` when the samples do not have one column per task coordinate."""
    if trajectory is None:
        task = description_samples(description, duration_s=duration_s, samples=samples)
    elif isinstance(trajectory, TaskSamples):
        if duration_s is not None or samples is not None:
            raise TrajectoryError("duration_s and samples apply to a trajectory to sample, not to given TaskSamples")
        task = trajectory
    elif isinstance(trajectory, TaskTrajectory):
        if duration_s is not None:
            raise TrajectoryError("duration_s applies to the description's own trajectory; build yours with the duration you want")
        count = samples if samples is not None else (description.trajectory or {}).get("samples", DEFAULT_SAMPLES)
        # a trajectory from data runs on its own rows unless a count is asked for
        task = sample(trajectory, None if samples is None and isinstance(trajectory, FileTrajectory) else count)
    else:
        raise TrajectoryError(f"trajectory must be TaskSamples, a trajectory with evaluate(time_s), or None; "
                              f"got {type(trajectory).__name__}")
    if task.position.shape[1] != description.dof:
        raise TrajectoryError(f"the trajectory has {task.position.shape[1]} task coordinates; {description.name} has "
                              f"{description.dof} ({', '.join(t.name for t in description.task_coordinates)})")
    return task


@dataclass(frozen=True)
class ValidationSetup:
    """A validation checked and ready to solve: every input error is raised while building it
    (:func:`prepare_validation`), before any trajectory is solved."""

    level: str
    description: Description
    screw_description: Description
    closed_loop: object  # pkm_dyn.pinocchio_model.ClosedLoopModel (pinocchio stays out of this module)
    screw_model: object  # pkm_dyn.screw.ScrewModel
    samples: TaskSamples
    threshold_rel: float
    #: the MuJoCo model (``engines`` with ``"mujoco"``), built here so that MuJoCo's own reading
    #: of the description fails before anything is solved; its pair with Pinocchio is compared at
    #: ``mujoco_threshold_rel`` (both read the full description: the exact level's, unless the
    #: caller gave a threshold)
    mujoco_model: object = None  # pkm_dyn.mujoco_model.MujocoModel (mujoco stays out of this module)
    mujoco_threshold_rel: float = EXACT_THRESHOLD_REL


def _check_task_samples(description: Description, trajectory: TaskSamples | TaskTrajectory | None,
                        duration_s: float | None, samples: int | None, option_names: dict[str, str], bodies: int,
                        limbs: int) -> TaskSamples:
    """The run's samples (:func:`task_samples`), with every bound of :mod:`.limits` checked and
    blamed on the option, or on the sidecar's key path for the description's own trajectory."""
    sidecar = description.sidecar_path
    kind = (description.trajectory or {}).get("type") if trajectory is None else None
    if duration_s is not None and kind in FIXED_DURATION_TYPES:
        raise OptionError(option_names["duration_s"], f"cannot change the {kind} trajectory of {sidecar}: its times come from "
                          f"{'the file' if kind == 'file' else 'its moves and dwells'} (use {option_names['samples']} to resample)")
    if duration_s is not None:
        duration_s = check_duration(duration_s, option=option_names["duration_s"])
    elif trajectory is None and description.trajectory:
        check_duration(description.trajectory.get("duration_s", 2.0), sidecar=sidecar)
    if samples is not None:
        samples = check_samples(samples, bodies=bodies, limbs=limbs, option=option_names["samples"])
    elif trajectory is None and description.trajectory:
        check_samples(description.trajectory.get("samples", DEFAULT_SAMPLES), bodies=bodies, limbs=limbs, sidecar=sidecar)
    try:
        task = task_samples(description, trajectory, duration_s=duration_s, samples=samples)
    except TrajectoryError as err:
        if trajectory is not None:
            raise
        message = str(err)
        prefix = f"{sidecar}: "
        raise DescriptionError(sidecar, message[len(prefix):] if message.startswith(prefix) else f"trajectory: {message}") from None
    if trajectory is not None:
        check_samples(task.count, bodies=bodies, limbs=limbs, option="trajectory")
    elif kind == "file":  # the file's rows, when no count was asked for
        check_samples(task.count, bodies=bodies, limbs=limbs, sidecar=sidecar)
    return task


def prepare_validation(
    description: str | Path | Description | None = None,
    trajectory: TaskSamples | TaskTrajectory | None = None,
    *,
    level: str = "exact",
    duration_s: float | None = None,
    samples: int | None = None,
    screw_spec: str | Path | Description | None = None,
    threshold_rel: float | None = None,
    option_names: dict[str, str] | None = None,
    engines: tuple[str, ...] = DEFAULT_ENGINES,
) -> ValidationSetup:
    """Load and check everything a validation needs (arguments as :func:`run_validation`), in
    the order a user would fix it: the options' bounds (:mod:`.limits`), the descriptions, the
    trajectory, the closed-loop model (home closure and mobility), then the home-level diagnosis
    of both solvers (dependent joints or task coordinates, condition numbers), so that the first
    error is the root cause. Nothing is solved along the trajectory yet.

    ``option_names``: how to name ``duration_s`` and ``samples`` in messages (the CLI passes
    ``--duration`` and ``--samples``); by default the keyword names. ``engines``: with
    ``"mujoco"``, the MuJoCo model is built too (a missing extra is one line, first).
    """
    from pkm_dyn import pinocchio_model, screw
    from pkm_dyn.pinocchio_model.diagnosis import check_home as pinocchio_check_home
    from pkm_dyn.screw.kinematics import check_home as screw_check_home

    names = {"duration_s": "duration_s", "samples": "samples", **(option_names or {})}
    if level not in THRESHOLDS:
        raise PkmDynError(f"unknown level {level!r} (use 'exact' or 'paper')")
    if threshold_rel is not None and not (np.isfinite(threshold_rel) and threshold_rel > 0.0):
        raise PkmDynError(f"threshold_rel must be a positive number, got {threshold_rel!r}")
    if duration_s is not None:
        check_duration(duration_s, option=names["duration_s"])
    mujoco_engine = load_mujoco_model() if "mujoco" in engines else None
    description = _as_description(description if description is not None else default_spec(level))
    screw_description = _as_description(screw_spec) if screw_spec is not None else description
    if screw_description.actuated_joints != description.actuated_joints or [
        vj.name for _, vj in screw_description.virtual_joints
    ] != [vj.name for _, vj in description.virtual_joints]:
        raise DescriptionError(screw_description.sidecar_path, "its actuated and virtual joints differ from the reference description's")
    bodies = max(len(d.massive_links()) for d in (description, screw_description))
    limbs = max(len(d.limbs) for d in (description, screw_description))
    task = _check_task_samples(description, trajectory, duration_s, samples, names, bodies, limbs)
    # builds the closed-loop model once; refuses a description whose actuators do not match its
    # mobility (nv - rank of the closure Jacobian at home) with a DescriptionError
    closed_loop = pinocchio_model.build_closed_loop_model(description)
    screw_model = screw.compile_description(screw_description)
    screw_check_home(screw_model)
    pinocchio_check_home(closed_loop)
    threshold = THRESHOLDS[level] if threshold_rel is None else float(threshold_rel)
    mujoco_model = mujoco_engine.build_mujoco_model(description) if mujoco_engine is not None else None
    return ValidationSetup(level=level, description=description, screw_description=screw_description,
                           closed_loop=closed_loop, screw_model=screw_model, samples=task, threshold_rel=threshold,
                           mujoco_model=mujoco_model,
                           mujoco_threshold_rel=EXACT_THRESHOLD_REL if threshold_rel is None else float(threshold_rel))


def paper_assumptions(level: str):
    """The screw solver's assumptions at ``level``: all of the paper's simplifications at the
    paper level (``PaperAssumptions.paper()``), none at the exact level."""
    from pkm_dyn import screw

    return screw.PaperAssumptions.paper() if level == "paper" else screw.PaperAssumptions.none()


def solve_validation(setup: ValidationSetup, *, show_progress: bool = True) -> ValidationRun:
    """Solve a prepared validation with both solvers and compare them (and, at the paper level,
    the ablation)."""
    from pkm_dyn import pinocchio_model, screw

    level, task = setup.level, setup.samples
    description, screw_description = setup.description, setup.screw_description
    timings: dict[str, float] = {}
    stages: dict[str, dict[str, float]] = {"pinocchio": {}, "screw": {}}
    start = time.perf_counter()
    reference = pinocchio_model.solve(setup.closed_loop, task, progress=ProgressBar("pinocchio model", enabled=show_progress),
                                      stage_seconds=stages["pinocchio"])
    timings["pinocchio_s"] = time.perf_counter() - start
    assumptions = paper_assumptions(level)
    start = time.perf_counter()
    candidate = screw.solve(screw_description, task, assumptions=assumptions, model=setup.screw_model,
                            progress=ProgressBar("screw-theory solver", enabled=show_progress),
                            stage_seconds=stages["screw"])
    timings["screw_s"] = time.perf_counter() - start
    for solver, seconds in stages.items():  # each solver's positions, kinematics, dynamics [s]
        timings.update({f"{solver}_{stage}_s": value for stage, value in sorted(seconds.items())})
    threshold = setup.threshold_rel
    indeterminate = tuple(reference.indeterminate_constraints)
    stated = tuple(candidate.indeterminate_constraints)
    length_m = mechanism_length_m(description)
    comparison = compare(reference.forces, candidate.forces, threshold, indeterminate, length_m, stated)
    reactions = None
    if reference.reactions is not None and candidate.reactions is not None:
        reactions = compare_reactions(reference.reactions, candidate.reactions, threshold, length_m)
    ablation: list[AblationRow] = []
    if level == "paper":
        start = time.perf_counter()
        cases = [("none (exact)", screw.PaperAssumptions.none())]
        for flag in ASSUMPTION_FLAGS:
            cases.append((flag + " alone", screw.PaperAssumptions(**{f: f == flag for f in ASSUMPTION_FLAGS})))
        cases.append(("all (paper)", assumptions))
        for label, case in cases:
            result = candidate if case == assumptions else screw.solve(screw_description, task, assumptions=case,
                                                                       model=setup.screw_model)
            ablation.append(AblationRow(label, _flags(case), compare(reference.forces, result.forces, threshold, indeterminate,
                                                                     length_m, tuple(result.indeterminate_constraints))))
        timings["ablation_s"] = time.perf_counter() - start
    third = None
    if setup.mujoco_model is not None:
        third = run_mujoco(setup.mujoco_model, task, reference, candidate, threshold, setup.mujoco_threshold_rel,
                           indeterminate, length_m, progress=ProgressBar("mujoco model", enabled=show_progress))
        timings["mujoco_s"] = third.seconds
    return ValidationRun(level=level, description=description, screw_description=screw_description, samples=task,
                         reference=reference, candidate=candidate, comparison=comparison, ablation=tuple(ablation),
                         timings_s=timings, reactions=reactions, mujoco=third)


def run_validation(
    description: str | Path | Description | None = None,
    trajectory: TaskSamples | TaskTrajectory | None = None,
    *,
    level: str = "exact",
    duration_s: float | None = None,
    samples: int | None = None,
    screw_spec: str | Path | Description | None = None,
    threshold_rel: float | None = None,
    show_progress: bool = True,
    engines: tuple[str, ...] = DEFAULT_ENGINES,
) -> ValidationRun:
    """Solve a trajectory with both solvers and compare them channel by channel.

    Args:
        description: a :class:`Description`, a sidecar or URDF path, or a shipped description's name
            (default: ``trimule``, at the paper level ``trimule_full``).
        trajectory: the motion to run: any :class:`TaskSamples` (your own arrays), a trajectory
            object with ``duration_s`` and ``evaluate(time_s)``, or None for the description's own.
        level: ``"exact"`` (same data both sides, round-off agreement) or ``"paper"`` (the screw
            solver under the paper's simplifications, with the ablation).
        duration_s, samples: override the sidecar trajectory's duration [s] and sample count
            (``samples`` also sets the count of a trajectory object).
        screw_spec: a different description for the screw solver (a perturbed or simplified model
            with the same joints); by default both read ``description``.
        threshold_rel: pass bound on every channel's max |residual| / peak (default the level's:
            ``EXACT_THRESHOLD_REL`` or ``PAPER_THRESHOLD_REL``).
        show_progress: draw a progress bar on stderr for long runs.
        engines: add ``"mujoco"`` for the third engine (:mod:`.engines`; a missing extra is a
            one-line error before anything runs); ``.mujoco`` then holds its pairs.

    Returns the :class:`ValidationRun` (``.passed``, ``.comparison``, ``.reference``,
    ``.candidate``); :func:`pkm_dyn.write_report` writes its report folder. Every input is checked
    first (:func:`prepare_validation`), then both solvers run (:func:`solve_validation`).
    """
    setup = prepare_validation(description, trajectory, level=level, duration_s=duration_s, samples=samples,
                               screw_spec=screw_spec, threshold_rel=threshold_rel, engines=engines)
    return solve_validation(setup, show_progress=show_progress)


#: The switches of ``pkm_dyn.screw.PaperAssumptions``, in the order of the ablation rows.
ASSUMPTION_FLAGS = ("neglect_s_joint_bodies", "neglect_armature", "diagonal_active_inertia")


#: The public name (``pkm_dyn.validate``).
validate = run_validation


def _flags(assumptions: object) -> dict[str, bool]:
    return {f: bool(getattr(assumptions, f)) for f in ASSUMPTION_FLAGS}


def format_ablation(run: ValidationRun) -> str:
    """Ablation table: worst max |residual| / peak per channel for each simplification."""
    if not run.ablation:
        return ""
    channels = [c.channel for c in run.comparison.channels]
    header = f"{'simplification':<36}" + "".join(f"{c:>11}" for c in channels)
    rows = [header, "-" * len(header)]
    for row in run.ablation:
        rows.append(f"{row.label:<36}" + "".join(f"{c.max_rel:11.2e}" for c in row.comparison.channels))
    return "\n".join(rows)


def verdict_line(run: ValidationRun) -> str:
    """``PASS`` or ``FAIL (...)`` with the reason: the worst channel, or the solvers'
    disagreement on indeterminacy."""
    if run.passed:
        return "PASS"
    c = run.comparison
    failed = [s for s in c.channels if not s.passed]
    reasons = [f"worst: {c.worst.channel}, {c.worst.max_rel:.3e}"] if failed else []
    if c.indeterminacy_disagreement:
        reasons.append(c.indeterminacy_disagreement)
    if run.reactions is not None and not run.reactions.passed:
        worst = run.reactions.worst
        reasons.append("joint reactions: indeterminacy flags differ" if worst is None or worst.passed
                       else f"worst joint reaction: {worst.joint}, {worst.max_rel:.3e}")
    if run.mujoco is not None and not run.mujoco.passed:
        failing = [(name, s) for name, comp in run.mujoco.pairs.items() for s in comp.channels if not s.passed]
        if failing:
            name, s = max(failing, key=lambda item: item[1].max_rel)
            reasons.append(f"worst {name}: {s.channel}, {s.max_rel:.3e}")
    return f"FAIL ({'; '.join(reasons)})"


#: the CLI options that set the generated TriMule full variant, and its parameter each sets
STUDY_OPTIONS = {"s_joint_mass": ("--s-joint-mass", "s_joint_mass_kg"), "socket_share": ("--socket-share", "socket_share"),
                 "screw_lead": ("--screw-lead", "screw_lead_m"), "rotor_inertia": ("--rotor-inertia", "rotor_inertia_kg_m2")}


def study_parameters(args: argparse.Namespace):
    """The description a paper-level CLI run validates and the study's base parameters:
    ``args.spec`` and None unless a generator option (:data:`STUDY_OPTIONS`) or ``--study`` is
    given; then a TriMule full variant generated from the options (only for ``--level paper``
    on the default ``trimule_full``). Raises :class:`~pkm_dyn.errors.OptionError` naming the option."""
    from pkm_dyn.errors import OptionError

    given = {key: getattr(args, key, None) for key in STUDY_OPTIONS}
    given = {key: value for key, value in given.items() if value is not None}
    study = bool(getattr(args, "study", False))
    if not given and not study:
        return args.spec, None
    option = "--study" if study else STUDY_OPTIONS[next(iter(given))][0]
    if study and getattr(args, "trajectory", None) is not None:
        raise OptionError("--study", "sweeps the duration of the description's own trajectory; it cannot run on --trajectory")
    if args.level != "paper":
        raise OptionError(option, "applies to the paper level only (add --level paper)")
    if args.spec not in (None, DEFAULT_SPECS["paper"]) or getattr(args, "screw_spec", None) is not None:
        raise OptionError(option, f"generates TriMule full variants: it runs on the default {DEFAULT_SPECS['paper']} only "
                                  "(no SPEC, no --screw-spec)")
    import dataclasses

    from pkm_dyn.mechanisms.trimule import FullParameters

    from .study import generated_description

    values = {}
    for key, value in given.items():
        values[STUDY_OPTIONS[key][1]] = value
    try:
        base = dataclasses.replace(FullParameters(), **values)
    except ValueError as err:
        name = str(err).split(": ", 1)[1].split(" ")[0]
        flag = next(o for o, p in STUDY_OPTIONS.values() if p == name)
        raise OptionError(flag, str(err).split(": ", 1)[1]) from None
    if study:
        from .study import DEFAULT_STUDY_SAMPLES, check_study

        check_study(args.study_durations, args.study_mass_ratios,
                    args.study_samples if args.study_samples is not None else DEFAULT_STUDY_SAMPLES)
    spec = generated_description(base) if given else args.spec
    return spec, base


def check_dpi(dpi: float | None) -> float:
    """``--dpi`` checked: 20 to 1200 (default 110)."""
    from pkm_dyn.errors import OptionError

    if dpi is None:
        return 110.0
    if not (np.isfinite(dpi) and 20.0 <= dpi <= 1200.0):
        raise OptionError("--dpi", f"must be between 20 and 1200, got {dpi!r}")
    return float(dpi)


def run_cli_validation(args: argparse.Namespace, workers: "FigureWorkers | None" = None) -> int:
    """``pkm-dyn validate``: check the inputs and ``--out``, run, print the table, write the
    report (atomically), return 0 / 1. ``workers``: figure workers already started (the CLI
    starts them first), else they start once the inputs are checked."""
    from .figure_workers import FigureWorkers, check_processes
    from .figures import parse_formats
    from .report import check_out_folder, parse_tables

    out = Path(args.out)
    check_out_folder(out)  # a bad --out fails before anything is solved, and nothing is created
    engines = parse_engines(getattr(args, "engines", None))
    formats = parse_formats(getattr(args, "format", "png"))
    dpi = check_dpi(getattr(args, "dpi", None))
    tables = parse_tables(getattr(args, "tables", "npz"))
    processes = check_processes(getattr(args, "jobs", None))
    spec, base = study_parameters(args)
    trajectory, samples = None, args.samples
    trajectory_file = getattr(args, "trajectory", None)
    if trajectory_file is not None:
        if args.duration is not None:
            raise OptionError("--duration", f"cannot change the trajectory of --trajectory {trajectory_file}: its times "
                                            "come from the file (use --samples to resample)")
        spec = load_description(spec if spec is not None else default_spec(args.level)) if not isinstance(spec, Description) else spec
        if samples is not None:
            check_samples(samples, bodies=len(spec.massive_links()), limbs=len(spec.limbs), option="--samples")
        trajectory, samples = read_trajectory(trajectory_file, spec, samples=samples), None
    setup = prepare_validation(spec, trajectory, level=args.level, duration_s=args.duration, samples=samples,
                               screw_spec=getattr(args, "screw_spec", None),
                               option_names={"duration_s": "--duration", "samples": "--samples"}, engines=engines)
    for warning in setup.samples.warnings:
        print(f"pkm-dyn: warning: {warning}", file=sys.stderr)
    # the inputs are good: the figure workers start now unless the caller started them (and stops them)
    with nullcontext(workers) if workers is not None else FigureWorkers(processes) as active:
        active.warn_if_unstarted()
        return _solve_and_report(args, setup, base, out, formats, dpi, tables, active)


def _solve_and_report(args: argparse.Namespace, setup: ValidationSetup, base, out: Path, formats: tuple[str, ...],
                      dpi: float, tables: tuple[str, ...], workers: "FigureWorkers") -> int:
    """``pkm-dyn validate`` after its inputs are checked: solve, print, write the report."""
    from .report import run_record, write_report

    run = solve_validation(setup, show_progress=not args.quiet)
    if getattr(args, "study", False):
        import dataclasses

        from .study import DEFAULT_STUDY_SAMPLES, run_study

        study = run_study(base, base_duration_s=float(run.samples.time_s[-1] - run.samples.time_s[0]),
                          durations_s=args.study_durations, mass_ratios=args.study_mass_ratios,
                          samples=args.study_samples if args.study_samples is not None else DEFAULT_STUDY_SAMPLES,
                          show_progress=not args.quiet)
        run = dataclasses.replace(run, study=study)
    d = run.description
    print(f"{d.name}: {run.samples.count} samples over {run.samples.time_s[-1]:.3g} s, level {run.level}, "
          f"threshold max|res|/peak < {run.comparison.threshold_rel:g}")
    print(format_table(run.comparison))
    if run.reactions is not None:
        print("\njoint reactions (parent on child, at the joint origin; residual over the six components in K):")
        print(format_reaction_table(run.reactions))
    if run.ablation:
        print("\nablation (max |residual| / peak, each simplification alone):")
        print(format_ablation(run))
    if run.study is not None:
        from .study import format_study

        print(f"\nsensitivity study ({run.study.samples} samples a point; worst max |residual| / peak over F_a / F_c "
              "of each simplification alone):")
        print(format_study(run.study))
    if run.mujoco is not None:
        print(format_pairs(run))
    sys.stdout.flush()
    paths = write_report(run, out, run_record(run, getattr(args, "argv", None)), formats=formats, dpi=dpi, tables=tables,
                         workers=workers)
    print(f"\n{verdict_line(run)}; report in {paths['residuals.json'].parent}")
    sys.stdout.flush()
    return 0 if run.passed else 1
