"""The validation suite: a YAML file of cases, each one validation run, summarised in one table.

The shipped suite is ``validation/suite.yaml`` of the repository, installed as package data of
``pkm_dyn.validation_suite``. A suite file is a mapping with one key, ``cases``: a list of

- ``description``: a shipped description's name, or a sidecar/URDF path (relative paths are
  taken from the suite file's folder; an existing path wins over a name);
- ``level``: ``exact`` or ``paper``;
- ``samples``: sample count of the description's own trajectory (at least 2);
- ``threshold``: the pass bound on every channel's max |residual| / peak [-];
- optional ``duration_s`` [s] (default the sidecar's), ``name`` (default ``description``, or
  ``description (level)`` when the level is not exact), and ``groups``: which compared groups
  decide the verdict, ``[forces, reactions]`` by default (``forces``: F_a and F_c;
  ``reactions``: the joint reactions, where both solvers give them).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING


from pkm_dyn.description.safe_yaml import read_yaml
from pkm_dyn.errors import PkmDynError

from .harness import THRESHOLDS, ValidationRun, run_validation

if TYPE_CHECKING:
    from .figure_workers import FigureWorkers

PACKAGE = "pkm_dyn.validation_suite"
CASE_KEYS = {"name", "description", "level", "samples", "threshold", "duration_s", "groups"}
GROUPS = ("forces", "reactions")
REQUIRED_CASE_KEYS = ("description", "level", "samples", "threshold")


def shipped_suite() -> Path:
    """The suite file shipped with pkm-dyn (``validation/suite.yaml`` of the repository)."""
    path = resources.files(PACKAGE) / "suite.yaml"
    if not isinstance(path, Path):
        raise PkmDynError(f"the shipped suite is not a plain file ({path}); install pkm-dyn unzipped (pip does)")
    return path


@dataclass(frozen=True)
class SuiteCase:
    """One case of a suite file (see the module docstring for the keys)."""

    name: str
    description: str
    level: str
    samples: int
    threshold: float
    duration_s: float | None = None
    groups: tuple[str, ...] = GROUPS


@dataclass(frozen=True)
class CaseResult:
    """A case and its validation run."""

    case: SuiteCase
    run: ValidationRun

    @property
    def passed(self) -> bool:
        """The verdict on the case's groups only."""
        forces = self.run.comparison.passed if "forces" in self.case.groups else True
        reactions = self.run.reactions is None or "reactions" not in self.case.groups or self.run.reactions.passed
        return forces and reactions


def _number(source: str, where: str, value: object, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not float(value).is_integer()):
        raise PkmDynError(f"{source}: {where}: {value!r} is not {'an integer' if integer else 'a number'}")
    return float(value)


def load_suite(path: str | Path) -> tuple[SuiteCase, ...]:
    """Read and check a suite file; every fault is one :class:`PkmDynError` naming the file and case."""
    path = Path(path)
    source = str(path)
    data = read_yaml(path, source, what="suite file").data  # one line for malformed YAML, duplicate keys, ...
    if not isinstance(data, dict) or set(data) != {"cases"} or not isinstance(data["cases"], list) or not data["cases"]:
        raise PkmDynError(f"{source}: a suite file is a mapping with one key, 'cases', a non-empty list")
    cases = []
    for index, item in enumerate(data["cases"]):
        where = f"cases[{index}]"
        if not isinstance(item, dict):
            raise PkmDynError(f"{source}: {where}: expected a mapping of {sorted(CASE_KEYS)}")
        unknown = sorted(set(item) - CASE_KEYS)
        if unknown:
            raise PkmDynError(f"{source}: {where}: unknown key(s) {unknown}; known keys: {sorted(CASE_KEYS)}")
        missing = [k for k in REQUIRED_CASE_KEYS if k not in item]
        if missing:
            raise PkmDynError(f"{source}: {where}: missing key(s) {missing}")
        level = item["level"]
        if level not in THRESHOLDS:
            raise PkmDynError(f"{source}: {where}: level {level!r} (use 'exact' or 'paper')")
        samples = _number(source, f"{where}.samples", item["samples"], integer=True)
        if samples < 2:
            raise PkmDynError(f"{source}: {where}.samples: need at least 2, got {int(samples)}")
        threshold = _number(source, f"{where}.threshold", item["threshold"])
        if not threshold > 0.0:
            raise PkmDynError(f"{source}: {where}.threshold: must be positive, got {threshold!r}")
        duration = item.get("duration_s")
        if duration is not None:
            duration = _number(source, f"{where}.duration_s", duration)
        groups = item.get("groups", list(GROUPS))
        if not isinstance(groups, list) or not groups or not set(groups) <= set(GROUPS):
            raise PkmDynError(f"{source}: {where}.groups: {groups!r} is not a non-empty list of {list(GROUPS)}")
        spec = str(item["description"])
        beside = path.parent / spec
        spec = str(beside) if beside.exists() else spec
        name = str(item.get("name", item["description"] if level == "exact" else f"{item['description']} ({level})"))
        if name in {c.name for c in cases}:
            raise PkmDynError(f"{source}: {where}: case name {name!r} is used twice (give one a 'name')")
        folder = _folder_name(name)
        if not folder:
            raise PkmDynError(f"{source}: {where}: case name {name!r} leaves no report folder name (--out OUT/<name>: "
                              "use letters or digits)")
        clash = next((c.name for c in cases if _folder_name(c.name) == folder), None)
        if clash is not None:
            raise PkmDynError(f"{source}: {where}: case name {name!r} gives the report folder {folder!r} of case "
                              f"{clash!r} (give one another 'name')")
        cases.append(SuiteCase(name=name, description=spec, level=str(level), samples=int(samples),
                               threshold=threshold, duration_s=duration,
                               groups=tuple(g for g in GROUPS if g in groups)))
    return tuple(cases)


def run_suite(cases: tuple[SuiteCase, ...], *, show_progress: bool = False,
              on_case: Callable[[CaseResult], None] | None = None,
              out_dir: Path | None = None, workers: FigureWorkers | None = None) -> list[CaseResult]:
    """Run every case in order; ``on_case`` sees each result as it is done (progress), and with
    ``out_dir`` each case's report folder is written to ``out_dir / <case name>``, its costliest
    figures drawn by ``workers`` where given (:mod:`.figure_workers`; started once, they serve
    every case)."""
    results = []
    for case in cases:
        run = run_validation(case.description, level=case.level, samples=case.samples, duration_s=case.duration_s,
                             threshold_rel=case.threshold, show_progress=show_progress)
        result = CaseResult(case, run)
        if out_dir is not None:
            from .report import write_report

            write_report(run, case_folder(out_dir, case), workers=workers)
        results.append(result)
        if on_case is not None:
            on_case(result)
    return results


def case_folder(out_dir: Path, case: SuiteCase) -> Path:
    """Where ``pkm-dyn suite --out OUT`` publishes ``case``'s report: ``OUT/<case name>``, the
    name reduced to letters, digits and ``-_.``."""
    return Path(out_dir) / _folder_name(case.name)


def _folder_name(case_name: str) -> str:
    """The case name as one folder name: letters, digits and ``-_.`` kept, anything else ``_``;
    no leading dot (never ``.`` or ``..``, no hidden folder); may be empty (refused by
    :func:`load_suite`)."""
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in case_name).lstrip("._").rstrip("_")


def _worst(run: ValidationRun, groups: tuple[str, ...]) -> tuple[str, str]:
    """The worst compared channel over the case's groups (forces, joint reactions) and its
    max |residual| / peak, as table cells."""
    candidates = []
    if "forces" in groups:
        candidates += [(c.max_rel, f"{c.channel} {c.name}") for c in run.comparison.channels if c.compared]
    if run.reactions is not None and "reactions" in groups:
        if not run.reactions.flags_agree:
            return "reaction flags differ", f"{'-':>13}"
        candidates += [(j.max_rel, f"reaction {j.joint}") for j in run.reactions.joints if j.compared]
    if not candidates:
        return "(none compared)", f"{'-':>13}"
    value, label = max(candidates, key=lambda item: item[0])
    return label[:16], f"{value:13.3e}"


def format_suite_table(results: list[CaseResult]) -> str:
    """One row per case: case, level, samples, worst channel (the actuation and constraint forces
    and, where both solvers give them, the joint reactions), its max|res|/peak, threshold, PASS/FAIL."""
    width = max([len("case")] + [len(r.case.name) for r in results])
    header = (f"{'case':<{width}} {'level':<5} {'samples':>7} {'worst channel':<16} {'max|res|/peak':>13} "
              f"{'threshold':>9} {'verdict':>7}")
    rows = [header, "-" * len(header)]
    for r in results:
        channel, value = _worst(r.run, r.case.groups)
        rows.append(f"{r.case.name:<{width}} {r.case.level:<5} {r.run.samples.count:>7d} {channel:<16} {value} "
                    f"{r.case.threshold:>9.3g} {'PASS' if r.passed else 'FAIL':>7}")
    passed = sum(r.passed for r in results)
    rows.append(f"{passed} of {len(results)} cases pass")
    return "\n".join(rows)
