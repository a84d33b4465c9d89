"""The ``pkm-dyn`` command line: ``list``, ``copy``, ``describe``, ``assemble``, ``init``, ``validate``,
``suite``, ``loads``, ``replay`` and ``sweep``. A description is a sidecar path, a URDF path with a
same-stem sidecar beside it, or a shipped description's name (``pkm-dyn list``).

``main(argv)`` is testable in-process. Exit status: 0 success, 1 a validation channel failed
(for ``loads``: its cross-check; for ``replay``: the Pinocchio replay is flagged; for ``sweep``: a
case's cross-check), 2 bad input or options (one-line message on stderr naming the
file, key, option or sample, no traceback), 130 interrupted (Ctrl-C; one line, no traceback, no
partial report).
"""
from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .errors import PkmDynError

#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130
#: Exit status when stdout is a pipe whose reader closed early: 128 + SIGPIPE, as a shell reports a
#: process killed by a broken pipe.
EXIT_BROKEN_PIPE = 141


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``pkm-dyn: error: ...``, exit 2), like
    every other bad input, instead of a usage block."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"pkm-dyn: error: {self.prog}: {message} (see {self.prog} --help)\n")


SPEC_HELP = "a shipped description's name (pkm-dyn list), a sidecar .yaml, or a .urdf with a same-stem sidecar beside it"


def _numbers(text: str) -> tuple[float, ...]:
    """A comma-separated list of numbers (argparse type)."""
    try:
        return tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expects comma-separated numbers, got {text!r}") from None


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("pkm-dyn")
    except metadata.PackageNotFoundError:
        return "0+unknown (not installed)"


def _list(args: argparse.Namespace) -> int:
    from .description.catalog import list_text

    print(list_text())
    print("\nuse a name wherever a description is asked for (pkm-dyn validate trimule); "
          "pkm-dyn copy NAME DIR writes one out for editing")
    return 0


def _copy(args: argparse.Namespace) -> int:
    from .description.catalog import copy_description

    written = copy_description(args.name, args.folder)
    for path in written:
        print(f"wrote {path}")
    sidecar = next(p for p in written if p.name in (f"{args.name}.yaml", f"{args.name}.yml"))
    print(f"edit them, then: pkm-dyn describe {sidecar} and pkm-dyn validate {sidecar}")
    return 0


def _describe(args: argparse.Namespace) -> int:
    from .description import load_description
    from .description.summary import describe_text

    if args.plot is not None:
        _plot_skeleton(args.spec, args.plot)
    description = load_description(args.spec)
    from .pinocchio_model import closure_jacobian_rank

    print(describe_text(description, closure_jacobian_rank(description)))
    return 0


def _plot_skeleton(spec: str, target: str) -> None:
    """``describe --plot FILE``: the skeleton at home, drawn before the home check so that an open
    loop is seen (its gap drawn) even when the description then fails to load."""
    from pathlib import Path

    from .description import load_description
    from .errors import OptionError
    from .harness.figures import FIGURE_FORMATS
    from .harness.skeleton_plot import plot_skeleton

    path = Path(target)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FIGURE_FORMATS:
        raise OptionError("--plot", f"{target}: the file name must end in .{', .'.join(FIGURE_FORMATS)}")
    if not path.parent.is_dir():
        raise OptionError("--plot", f"{target}: the folder {path.parent} does not exist")
    description = load_description(spec, check_home=False)
    plot_skeleton(description).savefig(path, format=fmt, dpi=110)
    print(f"wrote the skeleton at home to {path}")


def _assemble(args: argparse.Namespace) -> int:
    from .description import load_description
    from .description.loader import resolve_spec
    from .pinocchio_model.assemble import assemble_home, home_yaml, write_home

    description = load_description(args.spec, check_home=False)
    home = assemble_home(description)
    if args.write:
        sidecar, _ = resolve_spec(args.spec)
        from .description.catalog import descriptions_root

        if sidecar.resolve().is_relative_to(descriptions_root().resolve()):
            raise PkmDynError(f"{sidecar} is a shipped description; pkm-dyn copy it into a folder of yours "
                              "and assemble the copy")
        write_home(sidecar, home)
        load_description(args.spec)  # the written file must now load, home check included
        print(f"wrote the assembled home into {sidecar}")
    else:
        print(home_yaml(home), end="")
    return 0


def _init(args: argparse.Namespace) -> int:
    from .description.skeleton import write_skeleton

    target = write_skeleton(args.urdf, args.out)
    print(f"wrote the sidecar skeleton {target}: replace its <FILL ...> placeholders (its comments list the "
          f"URDF's joints and frames), then run `pkm-dyn assemble {target} --write`")
    return 0


def _validate(args: argparse.Namespace) -> int:
    from .harness.figure_workers import FigureWorkers, check_processes

    processes = check_processes(getattr(args, "jobs", None))  # a bad --jobs: one line, no process started
    # the figure workers start before this process imports the solvers, matplotlib and the
    # description: their own imports (about 1 s) then overlap all of that, not only the solve, and
    # a run of a few thousand samples finds them ready for its figures. A bad input stops them
    # unseen (the with block) before its one line is printed.
    with FigureWorkers(processes) as workers:
        from pkm_dyn.harness.harness import run_cli_validation

        return run_cli_validation(args, workers=workers)


def _loads(args: argparse.Namespace) -> int:
    from pkm_dyn.harness.loads_report import run_cli_loads

    return run_cli_loads(args)


def _suite(args: argparse.Namespace) -> int:
    from .harness.figure_workers import FigureWorkers, check_processes
    from .harness.report import check_out_folder, ensure_folder
    from .harness.suite import case_folder, format_suite_table, load_suite, run_suite, shipped_suite

    processes = check_processes(args.jobs)
    path = args.file if args.file is not None else shipped_suite()
    cases = load_suite(path)
    if args.out is not None:
        for case in cases:  # every case's report folder can be published: checked before any case runs
            check_out_folder(case_folder(args.out, case))
        ensure_folder(args.out)

    def progress(result) -> None:
        if not args.quiet:
            done = [c.name for c in cases].index(result.case.name) + 1
            print(f"suite: {done}/{len(cases)} {result.case.name}: {'PASS' if result.passed else 'FAIL'}",
                  file=sys.stderr, flush=True)

    if args.out is None:  # no report, no figure
        results = run_suite(cases, on_case=progress)
    else:
        with FigureWorkers(processes) as workers:
            workers.warn_if_unstarted()
            results = run_suite(cases, on_case=progress, out_dir=args.out, workers=workers)
    print(f"suite {path}: {len(cases)} cases")
    print(format_suite_table(results))
    if args.out is not None:
        print(f"reports in {args.out}")
    return 0 if all(r.passed for r in results) else 1


def _replay(args: argparse.Namespace) -> int:
    from pkm_dyn.harness.replay import run_cli_replay

    return run_cli_replay(args)


def _sweep(args: argparse.Namespace) -> int:
    try:
        from .sweep import run_study
    except ImportError as err:  # the optional extra is missing
        raise PkmDynError(f"pkm-dyn sweep needs the 'sweep' extra ({err.name} is missing): pip install 'pkm-dyn[sweep]'") from err

    result = run_study(args.study, args.out if args.out is not None else f"out/sweep/{Path(args.study).stem}",
                       workers=args.workers, scheduler=args.scheduler, show_progress=not args.quiet)
    study, rows = result.study, result.rows
    ok = [r for r in rows if r["status"] == "ok"]
    print(f"{study.name}: {len(rows)} cases on {result.run.workers} Dask worker(s) in {result.run.wall_s:.1f} s; "
          f"{len(ok)} ran ({len(ok) - len(result.cross_check_failed)} passed the cross-check), "
          f"{len(result.failed)} not run (unreachable or singular, error in the table)")
    peaks = [c for c in result.columns if c.startswith("peak |F_a")]
    for column in peaks:
        values = [r[column] for r in ok]
        if values:
            worst = max(ok, key=lambda r: r[column])
            print(f"  largest {column}: {max(values):.6g} (case {worst['case']})")
    for path in result.files:
        print(f"wrote {path}")
    return 1 if result.cross_check_failed else 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pkm-dyn",
        description="Dynamics of lower-mobility parallel manipulators: the screw-theory / virtual-work method "
                    "cross-checked against a Pinocchio closed-loop model.")
    parser.add_argument("--version", action="version", version=f"pkm-dyn {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("list", help="the shipped descriptions: name, f, mechanism and a one-line summary")
    p.set_defaults(run=_list)
    p = sub.add_parser("copy", help="write a shipped description's files (URDF, sidecar, README, data) into a folder for editing")
    p.add_argument("name", help="a shipped description's name (pkm-dyn list)")
    p.add_argument("folder", help="target folder (created; existing files are never overwritten)")
    p.set_defaults(run=_copy)
    p = sub.add_parser("describe", help="load a description and print its limbs, joints, closures, bodies, mobility")
    p.add_argument("spec", help=SPEC_HELP)
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="also draw its 3D skeleton at home (limbs, platform, closure gaps) into FILE (.png, .svg or .pdf)")
    p.set_defaults(run=_describe)
    p = sub.add_parser("assemble", help="close the loops from the sidecar's home after editing the geometry")
    p.add_argument("spec", help=SPEC_HELP)
    p.add_argument("--write", action="store_true", help="write the assembled home into the sidecar (else print it)")
    p.set_defaults(run=_assemble)
    p = sub.add_parser("init", help="write a commented sidecar skeleton for a URDF (or xacro) file")
    p.add_argument("urdf", help="the robot's .urdf, .xacro or .urdf.xacro file")
    p.add_argument("--out", default=None, help="the sidecar to write (default: ROBOT.yaml beside the URDF; never overwritten)")
    p.set_defaults(run=_init)
    p = sub.add_parser("validate", help="run both solvers on the description's trajectory and report residuals")
    p.add_argument("spec", nargs="?", default=None, help=SPEC_HELP + " (default: trimule; with --level paper, trimule_full)")
    p.add_argument("--out", default="out/validation", help="report folder (default: out/validation)")
    p.add_argument("--duration", type=float, default=None,
                   help="trajectory duration [s], 1e-3 to 1e6 (default: the sidecar's)")
    p.add_argument("--samples", type=int, default=None,
                   help="number of samples, 2 to a memory-based bound (at most 10 million; default: the sidecar's, "
                        "or a file trajectory's rows; with a file, the data are resampled evenly)")
    p.add_argument("--trajectory", default=None, metavar="FILE",
                   help="run this trajectory instead of the sidecar's: a CSV or NPZ of time and task coordinates, "
                        "or a YAML trajectory mapping (e.g. waypoints); see the README, 'Trajectories'")
    p.add_argument("--level", choices=("exact", "paper"), default="exact",
                   help="exact: same inertial data both sides; paper: screw solver under the paper's assumptions")
    p.add_argument("--screw-spec", default=None,
                   help="a different description for the screw solver (a perturbed model with the same joints)")
    p.add_argument("--engines", default=None,
                   help="engines to run and compare pairwise: screw,pinocchio (default) or screw,pinocchio,mujoco "
                        "(needs pip install 'pkm-dyn[mujoco]')")
    p.add_argument("--format", default="png", help="figure formats, comma-separated: png, svg, pdf (default: png; "
                                                  "PNG is always written, report.md shows it)")
    p.add_argument("--dpi", type=float, default=None, help="figure resolution [dots per inch], 20 to 1200 (default: 110)")
    p.add_argument("--tables", default="npz", help="formats of the full records (joint motion, closure forces, joint "
                                                   "reactions), comma-separated: npz (always), csv (default: npz)")
    p.add_argument("--jobs", type=int, default=None,
                   help="processes for the report's figures, 1 (none besides this one) to 64 (default: 2 on a "
                        "machine with two or more cores, else 1; no more workers start than the machine has other "
                        "cores, or than 6); the figures are the same files either way")
    study = p.add_argument_group("paper-level sensitivity study (--level paper, default trimule_full only)")
    study.add_argument("--study", action="store_true",
                       help="also sweep the duration and the S-joint mass ratio; the report adds the share curves")
    study.add_argument("--s-joint-mass", type=float, default=None,
                       help="mass of one S joint's internal bodies [kg] (default 2.3)")
    study.add_argument("--socket-share", type=float, default=None,
                       help="part of it in the socket welded to the platform, 0 to 1 exclusive (default 0.348)")
    study.add_argument("--screw-lead", type=float, default=None, help="screw lead [m/rev] (default 0.025)")
    study.add_argument("--rotor-inertia", type=float, default=None, help="rotor inertia [kg m^2] (default 5e-5)")
    study.add_argument("--study-durations", type=_numbers, default=(1.0, 2.0, 4.0, 8.0),
                       help="durations T [s] of the duration sweep (default 1,2,4,8)")
    study.add_argument("--study-mass-ratios", type=_numbers, default=(0.02, 0.05, 0.0862, 0.15, 0.25),
                       help="S-joint mass ratios (S-joint bodies / platform mass) of the mass sweep "
                            "(default 0.02,0.05,0.0862,0.15,0.25)")
    study.add_argument("--study-samples", type=int, default=None,
                       help="samples per study point (default 201)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_validate)
    p = sub.add_parser("loads", help="design loads (actuators, motors, joint bearings, URDF limits) under the sidecar's "
                                     "payload and process wrench; runs the cross-check too (exit 1 if it fails)")
    p.add_argument("spec", help=SPEC_HELP)
    p.add_argument("--out", default="out/loads", help="report folder (default: out/loads)")
    p.add_argument("--duration", type=float, default=None, help="trajectory duration [s] (default: the sidecar's)")
    p.add_argument("--samples", type=int, default=None, help="number of samples (default: the sidecar's)")
    p.add_argument("--format", default="png", help="figure formats, comma-separated: png, svg, pdf (default: png)")
    p.add_argument("--dpi", type=float, default=None, help="figure resolution [dots per inch], 20 to 1200 (default: 110)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_loads)
    p = sub.add_parser("suite", help="run every case of a suite file and summarise them in one table (exit 1 if any fails)")
    p.add_argument("file", nargs="?", default=None, help="suite YAML (default: the shipped validation/suite.yaml)")
    p.add_argument("--out", default=None, help="also write each case's report into OUT/<case>")
    p.add_argument("--quiet", action="store_true", help="no per-case progress on stderr")
    p.add_argument("--jobs", type=int, default=None,
                   help="with --out: processes for the reports' figures, as validate --jobs (default: 2 on a machine "
                        "with two or more cores, else 1)")
    p.set_defaults(run=_suite)
    p = sub.add_parser("replay", help="integrate the forward dynamics under the computed F_a and report the drift from the plan")
    p.add_argument("spec", help=SPEC_HELP)
    p.add_argument("--out", default="out/replay", help="report folder (default: out/replay)")
    p.add_argument("--step", type=float, default=4e-3, help="integration step h [s] (default 0.004; RK4; also run at h/2)")
    p.add_argument("--duration", type=float, default=None, help="trajectory duration [s] (default: the sidecar's)")
    p.add_argument("--perturb", type=float, default=0.0, help="scale F_a by (1 + PERTURB) (e.g. 0.01: a 1%% error)")
    p.add_argument("--engines", default=None, help="add mujoco to replay with MuJoCo's integrator as well")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_replay)
    p = sub.add_parser("sweep", help="a design study on Dask: parameters x trajectory families, one table row per case, "
                                     "a workspace map and a sensitivity plot (exit 1 if a case's cross-check fails)")
    p.add_argument("study", help="study YAML, or a shipped study's name (e.g. trimule_workspace)")
    p.add_argument("--out", default=None, help="output folder (default: out/sweep/<study>)")
    p.add_argument("--workers", type=int, default=2, help="worker processes of the local Dask cluster (default 2)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster (tcp://host:8786) instead of a local one")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)  # --help, --version, or a usage error in one line: SystemExit
    args.argv = argv
    try:
        return int(args.run(args))
    except PkmDynError as err:
        print(f"pkm-dyn: error: {_one_line(str(err))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        after = "; no report was written or replaced" if args.command == "validate" else ""
        print(f"pkm-dyn: interrupted (Ctrl-C){after}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader of stdout went away (`pkm-dyn list | head`): not an error of ours
        try:  # point stdout at /dev/null, so that flushing it at exit fails no second time
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):  # a stdout without a file descriptor
            pass
        return EXIT_BROKEN_PIPE
    except OSError as err:  # an unexpected failure to read or write a file: name it
        where = err.filename if err.filename is not None else "a file"
        print(f"pkm-dyn: error: {where}: {err.strerror or err}", file=sys.stderr)
        return 2


def _one_line(message: str) -> str:
    """The message on one line (a multi-line detail, e.g. from a parser, joined by ' | ')."""
    return " | ".join(part.strip() for part in message.splitlines() if part.strip())


if __name__ == "__main__":
    raise SystemExit(main())
