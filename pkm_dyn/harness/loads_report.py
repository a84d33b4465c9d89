"""``pkm-dyn loads SPEC``: the design-loads report of a trajectory under the description's loads.

It runs the exact-level cross-check (both solvers, forces and joint reactions) and states its
residual; the design numbers come from the reference (the Pinocchio model; the screw solver
agrees with it to the stated residual). Files: ``loads.json``, ``loads.md``, ``loads.csv`` (the actuator and motor time series),
``actuators.png`` (F_a, speed and power against time), ``force_speed.png`` (each actuator's
force-speed path over its URDF effort and velocity limits; the motor's torque-speed path beside
it when the sidecar gives a transmission), ``bearings.png`` (each joint's peak radial and axial
force and tilting moment), and ``run.json`` (the tool, its version, the date and the command line:
what marks the folder as a pkm-dyn report). The folder is published as the validation report is
(:func:`.report.publish_report`): written whole beside ``--out`` and renamed into place, so it is
never half-written; ``--out`` is checked before anything is solved.

Definitions (``docs/joint_reactions.md``): per actuator the peak |F_a|, RMS F_a, peak |qdot_a|,
peak |F_a qdot_a|; with a transmission of ratio r (joint displacement per motor radian:
lead / 2 pi or 1 / gear ratio) the motor speed ``qdot_a / r`` and torque
``(F_a - armature qddot_a) r + J_rotor qddot_a / r`` (no friction or efficiency). Per joint,
from its reaction in the child frame with the motion axis s: axial ``|f . s|``, radial
``|f - (f . s) s|``, tilting moment ``|m - (m . s) s|`` (revolute and prismatic joints); for an
S joint the force magnitude (it carries no moment); for a weld |f| and |m|. Each peak with its
time. Limits: every URDF effort limit of an actuated joint against |F_a|, every URDF velocity
limit against the joint's |rate|; each exceedance with its first time, worst time and value.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .harness import ValidationRun, run_validation
from pkm_dyn.results import write_csv

from .figures import DEFAULT_DPI, parse_formats, save_figure
from .report import MARKER, check_out_folder, publish_report, run_record, strict_json

RPM_PER_RAD_S = 60.0 / (2.0 * np.pi)


def _peak(values: np.ndarray, time_s: np.ndarray) -> tuple[float, float]:
    """(max |values|, its time [s])."""
    k = int(np.argmax(np.abs(values)))
    return float(np.abs(values[k])), float(time_s[k])


@dataclass(frozen=True)
class LoadsReport:
    """Everything ``pkm-dyn loads`` reports (``as_json`` is ``loads.json``)."""

    run: ValidationRun
    actuators: list[dict]
    bearings: list[dict]
    exceedances: list[dict]
    series: dict[str, np.ndarray]

    def cross_check(self) -> dict:
        run = self.run
        worst_force = run.comparison.worst
        worst_reaction = run.reactions.worst if run.reactions is not None else None
        return {
            "passed": bool(run.passed), "threshold_rel": float(run.comparison.threshold_rel),
            "worst_force_channel": {"channel": worst_force.channel, "joint": worst_force.name,
                                    "max_rel": float(worst_force.max_rel)},
            "worst_joint_reaction": None if worst_reaction is None else {
                "joint": worst_reaction.joint, "max_rel": float(worst_reaction.max_rel)},
            "indeterminate_reactions": list(run.reference.reactions.indeterminate) if run.reference.reactions else [],
        }

    def as_json(self) -> dict:
        d = self.run.description
        loads = d.loads
        doc = {
            "mechanism": d.name, "description": d.sidecar_path, "samples": int(self.run.samples.count),
            "duration_s": float(self.run.samples.time_s[-1] - self.run.samples.time_s[0]),
            "source": "pinocchio (reference); the screw solver agrees to cross_check's residual",
            "cross_check": self.cross_check(),
            "payload": None if loads.payload is None else {
                "frame": loads.payload.frame, "mass_kg": loads.payload.mass_kg, "com_m": loads.payload.com_m.tolist()},
            "process_wrench": None if loads.process_wrench is None else {
                "frame": loads.process_wrench.frame, "expressed_in": loads.process_wrench.expressed_in,
                "source": loads.process_wrench.source},
            "actuators": self.actuators, "bearings": self.bearings, "exceedances": self.exceedances,
            "assumptions": self.run.assumptions(),
        }
        return doc


def compute_loads(run: ValidationRun) -> LoadsReport:
    """The actuator, bearing and limit tables from a validation run's reference results."""
    d = run.description
    ref = run.reference
    t = ref.time_s
    clm_v = {name: ref.v_names.index(name) for name in ref.v_names}
    actuators, series = [], {"time [s]": t}
    for k, name in enumerate(d.actuated_joints):
        unit = d.actuator_units[k]
        rate_unit = "m/s" if unit == "N" else "rad/s"
        F = ref.F_a[:, k]
        _, speed, acc = ref.joint(name)
        power = F * speed
        joint = d.joints[name]
        row = {"joint": name, "force_unit": unit, "speed_unit": rate_unit}
        row["peak_force"], row["peak_force_time_s"] = _peak(F, t)
        row["rms_force"] = float(np.sqrt(np.mean(F ** 2)))
        row["peak_speed"], row["peak_speed_time_s"] = _peak(speed, t)
        row["peak_power_W"], row["peak_power_time_s"] = _peak(power, t)
        row["effort_limit"], row["velocity_limit"] = joint.effort, joint.velocity
        series[f"F_a {name} [{unit}]"] = F
        series[f"speed {name} [{rate_unit}]"] = speed
        series[f"power {name} [W]"] = power
        transmission = d.transmission.get(name)
        if transmission is not None:
            r = transmission.joint_per_motor_rad
            armature = d.armature.get(name, 0.0)
            omega = speed / r
            torque = (F - armature * acc) * r + transmission.rotor_inertia_kg_m2 * acc / r
            row["motor"] = {
                "kind": transmission.kind, "joint_per_motor_rad": r,
                "rotor_inertia_kg_m2": transmission.rotor_inertia_kg_m2,
                "peak_torque_N_m": _peak(torque, t)[0], "peak_torque_time_s": _peak(torque, t)[1],
                "rms_torque_N_m": float(np.sqrt(np.mean(torque ** 2))),
                "peak_speed_rad_s": _peak(omega, t)[0], "peak_speed_rpm": _peak(omega, t)[0] * RPM_PER_RAD_S,
                "peak_speed_time_s": _peak(omega, t)[1],
            }
            series[f"motor torque {name} [N m]"] = torque
            series[f"motor speed {name} [rad/s]"] = omega
        actuators.append(row)

    bearings = []
    reactions = ref.reactions
    for j, rj in enumerate(reactions.joints):
        f, m = reactions.wrench_child[:, j, :3], reactions.wrench_child[:, j, 3:]
        row = {"joint": rj.name, "kind": rj.kind, "indeterminate": rj.name in reactions.indeterminate}
        if rj.kind in ("revolute", "prismatic"):
            s = rj.axis_child
            axial = f @ s
            radial = np.linalg.norm(f - np.outer(axial, s), axis=1)
            about = m @ s
            tilting = np.linalg.norm(m - np.outer(about, s), axis=1)
            row["peak_axial_force_N"], row["peak_axial_force_time_s"] = _peak(axial, t)
            row["peak_radial_force_N"], row["peak_radial_force_time_s"] = _peak(radial, t)
            row["peak_tilting_moment_N_m"], row["peak_tilting_moment_time_s"] = _peak(tilting, t)
            row["peak_moment_about_axis_N_m"] = _peak(about, t)[0]
        elif rj.kind == "spherical":
            row["peak_force_N"], row["peak_force_time_s"] = _peak(np.linalg.norm(f, axis=1), t)
        else:
            row["peak_force_N"], row["peak_force_time_s"] = _peak(np.linalg.norm(f, axis=1), t)
            row["peak_moment_N_m"], row["peak_moment_time_s"] = _peak(np.linalg.norm(m, axis=1), t)
        bearings.append(row)

    exceedances = []
    for name, joint in d.joints.items():
        if not joint.is_moving or name not in clm_v:
            continue
        _, rate, _ = ref.joint(name)
        checks = []
        if joint.effort is not None and name in d.actuated_joints:
            k = d.actuated_joints.index(name)
            checks.append(("effort", joint.effort, ref.F_a[:, k], d.actuator_units[k]))
        if joint.velocity is not None:
            checks.append(("velocity", joint.velocity, rate, "m/s" if joint.type == "prismatic" else "rad/s"))
        for limit, bound, values, unit in checks:
            over = np.abs(values) > bound
            if over.any():
                worst = int(np.argmax(np.abs(values)))
                exceedances.append({"joint": name, "limit": limit, "limit_value": float(bound), "unit": unit,
                                    "first_time_s": float(t[int(np.flatnonzero(over)[0])]),
                                    "worst_time_s": float(t[worst]), "worst_value": float(values[worst]),
                                    "samples_over": int(over.sum())})
    return LoadsReport(run=run, actuators=actuators, bearings=bearings, exceedances=exceedances, series=series)


def _fmt(value: object, digits: int = 5) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def loads_markdown(report: LoadsReport) -> str:
    doc = report.as_json()
    cc = doc["cross_check"]
    lines = [f"# Design loads: {doc['mechanism']}", "",
             f"{doc['samples']} samples over {doc['duration_s']:.3g} s. Values from the Pinocchio model; the screw "
             f"solver agrees with it: cross-check **{'PASS' if cc['passed'] else 'FAIL'}** at max |residual| / peak < "
             f"{cc['threshold_rel']:g} (worst force channel {cc['worst_force_channel']['channel']} "
             f"{cc['worst_force_channel']['max_rel']:.2e}"
             + (f", worst joint reaction {cc['worst_joint_reaction']['joint']} {cc['worst_joint_reaction']['max_rel']:.2e}"
                if cc["worst_joint_reaction"] else "") + ").", ""]
    if doc["payload"] or doc["process_wrench"]:
        lines += ["## Loads", ""]
        if doc["payload"]:
            p = doc["payload"]
            lines.append(f"- payload {p['mass_kg']:g} kg on frame `{p['frame']}`, centre of mass {p['com_m']} m")
        if doc["process_wrench"]:
            w = doc["process_wrench"]
            lines.append(f"- process wrench at frame `{w['frame']}` ({w['expressed_in']} axes), {w['source']}")
        lines.append("")
    lines += ["## Actuators", "", "| joint | peak \\|F_a\\| | at [s] | RMS F_a | peak \\|speed\\| | at [s] | peak \\|power\\| [W] | at [s] | effort limit | velocity limit |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for a in doc["actuators"]:
        fu, su = a["force_unit"], a["speed_unit"]
        lines.append(f"| {a['joint']} | {_fmt(a['peak_force'])} {fu} | {a['peak_force_time_s']:.3f} | {_fmt(a['rms_force'])} {fu} | "
                     f"{_fmt(a['peak_speed'])} {su} | {a['peak_speed_time_s']:.3f} | {_fmt(a['peak_power_W'])} | "
                     f"{a['peak_power_time_s']:.3f} | {_fmt(a['effort_limit'])} {fu} | {_fmt(a['velocity_limit'])} {su} |")
    motors = [a for a in doc["actuators"] if "motor" in a]
    if motors:
        lines += ["", "### Motors (through the sidecar's transmission; no friction or efficiency)", "",
                  "| joint | transmission | peak \\|torque\\| [N m] | at [s] | RMS torque [N m] | peak speed [rpm] | at [s] |",
                  "|---|---|---|---|---|---|---|"]
        for a in motors:
            mo = a["motor"]
            lines.append(f"| {a['joint']} | {mo['kind']}, {mo['joint_per_motor_rad']:.4g} per rad | {_fmt(mo['peak_torque_N_m'])} | "
                         f"{mo['peak_torque_time_s']:.3f} | {_fmt(mo['rms_torque_N_m'])} | {_fmt(mo['peak_speed_rpm'])} | "
                         f"{mo['peak_speed_time_s']:.3f} |")
    lines += ["", "## Joint loads for bearing selection (docs/joint_reactions.md)", "",
              "| joint | kind | peak radial [N] | at [s] | peak axial [N] | at [s] | peak tilting [N m] | at [s] |",
              "|---|---|---|---|---|---|---|---|"]
    for b in doc["bearings"]:
        mark = " *" if b["indeterminate"] else ""
        if b["kind"] in ("revolute", "prismatic"):
            lines.append(f"| {b['joint']}{mark} | {b['kind']} | {_fmt(b['peak_radial_force_N'])} | {b['peak_radial_force_time_s']:.3f} | "
                         f"{_fmt(b['peak_axial_force_N'])} | {b['peak_axial_force_time_s']:.3f} | "
                         f"{_fmt(b['peak_tilting_moment_N_m'])} | {b['peak_tilting_moment_time_s']:.3f} |")
        elif b["kind"] == "spherical":
            lines.append(f"| {b['joint']}{mark} | S joint | {_fmt(b['peak_force_N'])} (\\|f\\|) | {b['peak_force_time_s']:.3f} | - | - | - | - |")
        else:
            lines.append(f"| {b['joint']}{mark} | weld | {_fmt(b['peak_force_N'])} (\\|f\\|) | {b['peak_force_time_s']:.3f} | - | - | "
                         f"{_fmt(b['peak_moment_N_m'])} (\\|m\\|) | {b['peak_moment_time_s']:.3f} |")
    if any(b["indeterminate"] for b in doc["bearings"]):
        lines += ["", "\\* depends on the redundant closures' modelling choice (the minimum-norm closure forces)."]
    lines += ["", "## URDF limits", ""]
    if doc["exceedances"]:
        lines += ["| joint | limit | value | first over at [s] | worst at [s] | worst value | samples over |", "|---|---|---|---|---|---|---|"]
        for e in doc["exceedances"]:
            lines.append(f"| {e['joint']} | {e['limit']} | {_fmt(e['limit_value'])} {e['unit']} | {e['first_time_s']:.3f} | "
                         f"{e['worst_time_s']:.3f} | {_fmt(e['worst_value'])} {e['unit']} | {e['samples_over']} |")
    else:
        lines.append("No URDF effort or velocity limit is exceeded.")
    lines += ["", "## Assumptions", ""] + [f"- {a}" for a in doc["assumptions"]] + [""]
    lines += ["![actuators](actuators.png)", "", "![force-speed](force_speed.png)", "", "![bearings](bearings.png)", ""]
    return "\n".join(lines)


def plot_actuators(report: LoadsReport) -> Figure:
    t = report.series["time [s]"]
    acts = report.actuators
    fig = Figure(figsize=(11.0, 7.5))
    axes = fig.subplots(3, 1, sharex=True)
    for a in acts:
        name, fu, su = a["joint"], a["force_unit"], a["speed_unit"]
        axes[0].plot(t, report.series[f"F_a {name} [{fu}]"], label=name)
        axes[1].plot(t, report.series[f"speed {name} [{su}]"], label=name)
        axes[2].plot(t, report.series[f"power {name} [W]"], label=name)
    axes[0].set_ylabel("actuator force F_a [N or N m]")
    axes[1].set_ylabel("joint speed [m/s or rad/s]")
    axes[2].set_ylabel("power F_a qdot_a [W]")
    axes[2].set_xlabel("time t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{report.run.description.name}: actuators", fontsize=11)
    fig.tight_layout()
    return fig


def plot_force_speed(report: LoadsReport) -> Figure:
    acts = report.actuators
    motors = any("motor" in a for a in acts)
    fig = Figure(figsize=(5.0 * (2 if motors else 1), 4.5))
    axes = fig.subplots(1, 2 if motors else 1, squeeze=False)[0]
    ax = axes[0]
    for a in acts:
        name, fu, su = a["joint"], a["force_unit"], a["speed_unit"]
        line, = ax.plot(report.series[f"speed {name} [{su}]"], report.series[f"F_a {name} [{fu}]"], label=name)
        if a["effort_limit"] is not None and a["velocity_limit"] is not None:
            e, v = a["effort_limit"], a["velocity_limit"]
            ax.plot([-v, v, v, -v, -v], [-e, -e, e, e, -e], ls=":", color=line.get_color(), lw=1.0)
    ax.set_xlabel("joint speed [m/s or rad/s]")
    ax.set_ylabel("actuator force F_a [N or N m]")
    ax.set_title("force-speed path; dotted: URDF effort and velocity limits", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    peak_f = max(a["peak_force"] for a in acts)
    peak_v = max(a["peak_speed"] for a in acts)
    efforts = [a["effort_limit"] for a in acts if a["effort_limit"] is not None]
    velocities = [a["velocity_limit"] for a in acts if a["velocity_limit"] is not None]
    # the limits in view unless they are far (> 5x) outside the path, which they then say in text
    span_f = max([peak_f] + [e for e in efforts if e < 5.0 * peak_f])
    span_v = max([peak_v] + [v for v in velocities if v < 5.0 * peak_v])
    ax.set_xlim(-1.15 * span_v, 1.15 * span_v)
    ax.set_ylim(-1.15 * span_f, 1.15 * span_f)
    outside = [f"{a['joint']}: {a['effort_limit']:g} {a['force_unit']}, {a['velocity_limit']:g} {a['speed_unit']}"
               for a in acts if a["effort_limit"] is not None and a["velocity_limit"] is not None
               and (a["effort_limit"] > 1.15 * span_f or a["velocity_limit"] > 1.15 * span_v)]
    if outside:
        ax.text(0.02, 0.02, "limits outside the view:\n" + "\n".join(outside), transform=ax.transAxes, fontsize=7,
                va="bottom")
    if motors:
        ax = axes[1]
        for a in acts:
            if "motor" in a:
                name = a["joint"]
                ax.plot(report.series[f"motor speed {name} [rad/s]"] * RPM_PER_RAD_S,
                        report.series[f"motor torque {name} [N m]"], label=name)
        ax.set_xlabel("motor speed [rpm]")
        ax.set_ylabel("motor torque [N m]")
        ax.set_title("motor torque-speed path (transmission)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{report.run.description.name}: force-speed", fontsize=11)
    fig.tight_layout()
    return fig


def plot_bearings(report: LoadsReport) -> Figure:
    rows = report.bearings
    fig = Figure(figsize=(max(7.0, 0.5 * len(rows) + 2.0), 6.5))
    ax_f, ax_m = fig.subplots(2, 1, sharex=True)
    x = np.arange(len(rows))
    radial = [b.get("peak_radial_force_N", b.get("peak_force_N", 0.0)) for b in rows]
    axial = [b.get("peak_axial_force_N", 0.0) for b in rows]
    tilting = [b.get("peak_tilting_moment_N_m", b.get("peak_moment_N_m", 0.0)) for b in rows]
    ax_f.bar(x - 0.2, radial, 0.4, label="peak radial force (S joint, weld: |f|)")
    ax_f.bar(x + 0.2, axial, 0.4, label="peak axial force")
    ax_m.bar(x, tilting, 0.5, color="tab:green", label="peak tilting moment (weld: |m|)")
    ax_f.set_ylabel("force [N]")
    ax_m.set_ylabel("moment [N m]")
    ax_m.set_xticks(x, [b["joint"] + (" *" if b["indeterminate"] else "") for b in rows], rotation=60, ha="right", fontsize=8)
    for ax in (ax_f, ax_m):
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    note = " (* indeterminate: minimum-norm choice)" if any(b["indeterminate"] for b in rows) else ""
    fig.suptitle(f"{report.run.description.name}: joint loads for bearing selection{note}", fontsize=11)
    fig.tight_layout()
    return fig


def write_loads_report(report: LoadsReport, out_dir: Path, *, formats: str | tuple[str, ...] = ("png",),
                       dpi: float = DEFAULT_DPI, record: dict | None = None) -> dict[str, Path]:
    """Write the loads report folder ``out_dir`` atomically (module docstring); the figures as
    PNG (``loads.md`` shows them) and in any other of ``formats`` (png, svg, pdf) at ``dpi``
    [dots per inch]. ``record``: the ``run.json`` document (default
    :func:`~.report.run_record` without a command line). Returns the files by name.

    Raises :class:`~pkm_dyn.errors.OptionError` for an ``out_dir`` that is not empty and not a
    pkm-dyn report, :class:`~pkm_dyn.errors.PkmDynError` naming the path for a value that is not
    finite or any failure to write."""
    formats = ("png",) + tuple(f for f in parse_formats(formats) if f != "png")
    out = Path(out_dir)
    check_out_folder(out)
    document = strict_json(report.as_json(), out / "loads.json")
    marker = strict_json(run_record(report.run) if record is None else record, out / MARKER)

    def write(folder: Path) -> dict[str, Path]:
        paths = {"loads.json": folder / "loads.json", "loads.md": folder / "loads.md"}
        paths["loads.json"].write_text(document)
        for stem, plot in (("actuators", plot_actuators), ("force_speed", plot_force_speed), ("bearings", plot_bearings)):
            paths.update(save_figure(plot(report), folder, stem, formats, dpi))
        paths["loads.csv"] = write_csv(folder / "loads.csv", report.series)
        paths["loads.md"].write_text(loads_markdown(report))
        paths[MARKER] = folder / MARKER
        paths[MARKER].write_text(marker)
        return paths

    return publish_report(out, write)


def run_cli_loads(args: argparse.Namespace) -> int:
    """``pkm-dyn loads``: the cross-check and the design-loads report; exit 0 when the
    cross-check passes, 1 when it fails (the report is written either way)."""
    from .harness import check_dpi

    formats = parse_formats(getattr(args, "format", "png"))
    dpi = check_dpi(getattr(args, "dpi", None))
    check_out_folder(Path(args.out))  # a bad --out fails before anything is solved, and nothing is created
    run = run_validation(args.spec, level="exact", duration_s=args.duration, samples=args.samples,
                         show_progress=not args.quiet)
    report = compute_loads(run)
    paths = write_loads_report(report, Path(args.out), formats=formats, dpi=dpi,
                               record=run_record(run, getattr(args, "argv", None)))
    cc = report.cross_check()
    print(f"{run.description.name}: {run.samples.count} samples over {run.samples.time_s[-1]:.3g} s")
    for a in report.actuators:
        print(f"  {a['joint']}: peak |F_a| {a['peak_force']:.5g} {a['force_unit']} at {a['peak_force_time_s']:.3f} s, "
              f"RMS {a['rms_force']:.5g}, peak speed {a['peak_speed']:.4g} {a['speed_unit']}, peak power {a['peak_power_W']:.5g} W")
    for e in report.exceedances:
        print(f"  LIMIT: {e['joint']} {e['limit']} {e['limit_value']:g} {e['unit']} exceeded from {e['first_time_s']:.3f} s, "
              f"worst {e['worst_value']:.5g} at {e['worst_time_s']:.3f} s")
    worst = cc["worst_joint_reaction"]
    print(f"cross-check {'PASS' if cc['passed'] else 'FAIL'}: worst force channel {cc['worst_force_channel']['max_rel']:.2e}"
          + (f", worst joint reaction {worst['max_rel']:.2e}" if worst else "") + f" of peak; report in {paths['loads.md'].parent}")
    sys.stdout.flush()
    return 0 if cc["passed"] else 1


__all__ = ["LoadsReport", "compute_loads", "loads_markdown", "write_loads_report", "run_cli_loads"]
