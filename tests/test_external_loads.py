"""External loads (payload, process wrench) in both solvers, each against an independent
reference: a hand-derived static equilibrium of the loaded TriMule (F_a and every joint
reaction), the closed-form generalised Jacobian W, the power balance with the external power,
and a payload against the same mass merged into the platform's URDF inertial."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pkm_dyn import pinocchio_model, screw
from pkm_dyn.cli import main
from pkm_dyn.description import link_placements, load_description
from pkm_dyn.mechanisms import trimule
from pkm_dyn.screw.dynamics import PaperAssumptions
from pkm_dyn.trajectory import TaskSamples, description_samples

from .conftest import TRIMULE_DIR, assert_generated_text, edit
from .test_screw_dynamics import _closed_form_W, _energy

LOADED = TRIMULE_DIR / "trimule_loaded.yaml"


def _at_rest(A_point: np.ndarray) -> TaskSamples:
    p = np.atleast_2d(np.asarray(A_point, dtype=float))
    return TaskSamples(time_s=np.zeros(len(p)), position=p, velocity=np.zeros_like(p), acceleration=np.zeros_like(p))


def _both(description, samples):
    return screw.solve(description, samples), pinocchio_model.solve(description, samples)


# ---- a hand-derived static case: the loaded TriMule at rest at home ----------------------------
#: the bodies distal to each passive joint (docs/method.md's TriMule; paper model), and the P joints
DISTAL = {
    "L1_U1": ("L1_ucross", "L1_cylinder", "L1_rod"), "L1_U2": ("L1_cylinder", "L1_rod"), "L1_P": ("L1_rod",),
    "L2_R1": ("L2_cylinder", "L2_rod"), "L2_R": ("L2_cylinder", "L2_rod"), "L2_P": ("L2_rod",),
    "L3_R1": ("L3_cylinder", "L3_rod"), "L3_R": ("L3_cylinder", "L3_rod"), "L3_P": ("L3_rod",),
    "R1": ("rotary_frame", "sleeve"), "R2": ("sleeve",), "P4": (),
}
LIMB_OF = {name: int(name[1]) if name.startswith("L") else 4 for name in DISTAL}


def _static_reference(description) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """F_a [N] and every joint's reaction (f; m) about its origin in K [N, N m] of the TriMule at
    rest at its home, from statics written by hand on the description's geometry: unknowns the
    forces F_Si [N] each RPS/UPS limb applies on the platform at its S centre (9) and limb 4's
    wrench (f4; m4) on the platform about O (6); equations the platform's balance (6) and, for
    every passive joint, zero load along its motion (12: U1, U2 of limb 1, R1', R of limbs 2-3,
    R1, R2, P4 of limb 4). A joint's reaction is then the limb's load on the platform less the
    weight of the bodies distal to it; F_a the P joint's reaction along its axis."""
    T = link_placements(description.base_link, description.joints, description.home)
    g = np.asarray(description.gravity_m_s2)

    def weight_O(link: str, mass: float, com: np.ndarray) -> np.ndarray:
        c = T[link][:3, :3] @ com + T[link][:3, 3]
        return np.concatenate([mass * g, np.cross(c, mass * g)])

    def link_weight(link: str) -> np.ndarray:
        inertial = description.links[link].inertial
        return weight_O(link, inertial.mass_kg, inertial.com_m)

    def force_at(point: np.ndarray) -> np.ndarray:  # (6, 3): force f through point -> wrench about O
        return np.vstack([np.eye(3), np.array([np.cross(point, e) for e in np.eye(3)]).T])

    S = {i: T[f"platform_S{i}"][:3, 3] for i in (1, 2, 3)}
    # platform: sum_i F_Si + w4 + platform weight + payload weight + process wrench = 0 (about O)
    rows, rhs = [], []
    M = np.zeros((6, 15))
    for i in (1, 2, 3):
        M[:, 3 * (i - 1): 3 * i] = force_at(S[i])
    M[:, 9:] = np.eye(6)
    payload, process = description.loads.payload, description.loads.process_wrench
    load = link_weight("platform") + weight_O(payload.frame, payload.mass_kg, payload.com_m)
    R_tool, p_tool = T[process.frame][:3, :3], T[process.frame][:3, 3]
    f_ext, m_ext = R_tool @ process.wrench[:3], R_tool @ process.wrench[3:]  # expressed in the tool frame
    load = load + np.concatenate([f_ext, m_ext + np.cross(p_tool, f_ext)])
    rows.append(M)
    rhs.append(-load)

    def reaction_map(name: str) -> tuple[np.ndarray, np.ndarray]:
        """(6, 15) map and (6,) offset: the joint's reaction about O = map x + offset."""
        limb = LIMB_OF[name]
        A = np.zeros((6, 15))
        if limb == 4:
            A[:, 9:] = np.eye(6)
        else:
            A[:, 3 * (limb - 1): 3 * limb] = force_at(S[limb])
        return A, -sum((link_weight(link) for link in DISTAL[name]), np.zeros(6))

    def motion_row(name: str) -> tuple[np.ndarray, float]:
        joint = description.joints[name]
        s, o = T[joint.child][:3, :3] @ joint.axis, T[joint.child][:3, 3]
        twist = np.concatenate([s, np.zeros(3)]) if joint.type == "prismatic" else np.concatenate([np.cross(o, s), s])
        A, offset = reaction_map(name)
        return twist @ A, float(twist @ offset)  # reaction . unit twist about O = generalised force

    for name in DISTAL:
        if name not in description.actuated_joints:
            row, offset = motion_row(name)
            rows.append(row[None, :])
            rhs.append(np.array([-offset]))
    x = np.linalg.solve(np.vstack(rows), np.concatenate(rhs))
    F_a = np.array([sum(motion_row(name)[0] * x) + motion_row(name)[1] for name in description.actuated_joints])
    reactions = {}
    for name in DISTAL:
        A, offset = reaction_map(name)
        w_O = A @ x + offset
        o = T[description.joints[name].child][:3, 3]
        reactions[name] = np.concatenate([w_O[:3], w_O[3:] - np.cross(o, w_O[:3])])
    for i in (1, 2, 3):
        reactions[f"S{i}"] = np.concatenate([x[3 * (i - 1): 3 * i], np.zeros(3)])
    return F_a, reactions


def test_the_loaded_trimule_at_rest_matches_hand_statics() -> None:
    """The kept description with a payload and a drilling wrench: both solvers' F_a and every
    joint reaction equal the hand-derived static equilibrium at home."""
    description = load_description(LOADED)
    assert description.loads.payload is not None and description.loads.process_wrench is not None
    F_a, reactions = _static_reference(description)
    samples = _at_rest(trimule.home_position())
    peak = max(float(np.linalg.norm(w[:3])) for w in reactions.values())
    assert peak > 1e3 and np.abs(F_a).min() > 100.0  # [N]: the case carries load
    for result in _both(description, samples):
        # round-off of 6x6 (screw), KKT (Pinocchio) and 15x15 (reference) solves on ~2 kN loads
        np.testing.assert_allclose(result.forces.F_a[0], F_a, rtol=0, atol=1e-9 * peak, err_msg=result.forces.solver)
        record = result.reactions
        assert set(record.names) == set(reactions)
        for name, wrench in reactions.items():
            np.testing.assert_allclose(record.wrench_K[0, record.index(name)], wrench, rtol=0, atol=1e-9 * peak,
                                       err_msg=f"{record.solver} {name}")


# ---- statics: the process wrench through the generalised Jacobian --------------------------------
@pytest.mark.parametrize("expressed_in", ["K", "tool"])
def test_statics_balance_the_process_wrench_through_W(trimule_copy: Path, expressed_in: str) -> None:
    """At rest, the change of F = (F_a; F_c) due to a process wrench at the off-centre frame
    platform_S1 satisfies W dF = -w_ext (A = I for the TriMule), with the closed-form W of
    docs/method.md and w_ext moved to A by hand; both solvers."""
    sidecar = trimule_copy / "trimule.yaml"
    force, moment = np.array([120.0, -340.0, 560.0]), np.array([15.0, 4.0, -9.0])
    base = load_description(sidecar)
    sidecar.write_text(sidecar.read_text() + (
        f"process_wrench: {{frame: platform_S1, expressed_in: {expressed_in}, force_N: {force.tolist()}, "
        f"moment_N_m: {moment.tolist()}}}\n"))
    loaded = load_description(sidecar)
    rng = np.random.default_rng(3)
    points = np.array([0.0, -0.145, 0.75]) + rng.uniform(-0.25, 0.25, (3, 3))
    for k, point in enumerate(points):
        samples = _at_rest(point)
        pose = trimule.inverse_kinematics(point)
        R = pose.R_platform  # platform_S1 has the platform's axes, origin A + R a1
        f_K, m_K = (force, moment) if expressed_in == "K" else (R @ force, R @ moment)
        w_A = np.concatenate([f_K, m_K + np.cross(R @ trimule.A_OFFSETS_M[1], f_K)])
        W = _closed_form_W(point)
        for solver in (screw.solve, pinocchio_model.solve):
            with_w, without = solver(loaded, samples).forces, solver(base, samples).forces
            dF = np.concatenate([with_w.F_a - without.F_a, with_w.F_c - without.F_c], axis=1)[0]
            assert np.abs(dF).max() > 50.0
            # round-off of the solves on ~1e3 N; W's columns are unit
            np.testing.assert_allclose(W @ dF, -w_A, rtol=0, atol=1e-9 * np.abs(w_A).max(),
                                       err_msg=f"{solver.__module__} pose {k}")


# ---- power balance with the external power ---------------------------------------------------------
def _wrench_csv(path: Path, duration_s: float) -> None:
    t = np.linspace(0.0, duration_s, 41)
    lines = ["time_s,fx_N,fy_N,fz_N,mx_N_m,my_N_m,mz_N_m"]
    for ti in t:
        w = [300 * np.sin(3 * ti), -200 * np.cos(2 * ti), -900 + 100 * ti, 5 * np.sin(ti), 0.0, -7.0]
        lines.append(",".join(repr(float(v)) for v in [ti] + w))
    path.write_text("\n".join(lines) + "\n")


def test_power_balance_gains_the_external_power(trimule_copy: Path) -> None:
    """F_a . qdot_a + w_ext . $t = d/dt (kinetic + potential energy) along the loaded TriMule's
    trajectory with a time-varying process wrench from a CSV (payload in the energy), for the
    screw solver (its own body twists) and the Pinocchio model (its own energies)."""
    sidecar = trimule_copy / "trimule_loaded.yaml"
    _wrench_csv(trimule_copy / "drill.csv", 2.0)
    edit(sidecar, "  force_N: [0.0, 0.0, -1028.6007608425348]\n  moment_N_m: [0.0, 0.0, -7.2]\n", "  csv: drill.csv\n")
    description = load_description(sidecar)
    samples = description_samples(description, samples=801)
    dt = samples.time_s[1] - samples.time_s[0]
    result = screw.solve(description, samples)
    energy = _energy(description, result, PaperAssumptions.none())
    d_energy = (-energy[4:] + 8 * energy[3:-1] - 8 * energy[1:-3] + energy[:-4]) / (12 * dt)
    external = np.einsum("ni,ni->n", result.external_wrench_A_K, result.platform_twist_K)
    actuators = np.sum(result.forces.F_a * result.qdot[:, :3], axis=1)
    scale = np.abs(external).max()
    assert scale > 100.0  # [W] the process wrench does work
    # fourth-order differences as in test_screw_dynamics (truncation ~1e-7 W): 1e-6 of the peak
    np.testing.assert_allclose((actuators + external)[2:-2], d_energy, rtol=0, atol=1e-6 * np.abs(actuators).max())
    # the Pinocchio model: the same identity with its own energies and platform velocity
    clm = pinocchio_model.build_closed_loop_model(description)
    pin_result = pinocchio_model.solve_model(clm, samples)
    data = clm.model.createData()
    E = np.array([pin.computeKineticEnergy(clm.model, data, q, v) + pin.computePotentialEnergy(clm.model, data, q)
                  for q, v in zip(pin_result.q, pin_result.v)])
    dE = (-E[4:] + 8 * E[3:-1] - 8 * E[1:-3] + E[:-4]) / (12 * dt)
    tool = clm.model.getFrameId("A")
    power_ext = []
    wrench = description.loads.process_wrench.sample(samples.time_s)
    for k, (q, v) in enumerate(zip(pin_result.q, pin_result.v)):
        pin.forwardKinematics(clm.model, data, q, v)
        oMf = pin.updateFramePlacement(clm.model, data, tool)
        velocity = pin.getFrameVelocity(clm.model, data, tool, pin.LOCAL)  # tool frame axes, at its origin
        power_ext.append(wrench[k] @ velocity.vector)  # wrench given in the tool frame's axes
    power = np.einsum("kj,kj->k", pin_result.F_a, pin_result.v[:, clm.actuated_v]) + np.array(power_ext)
    np.testing.assert_allclose(power[2:-2], dE, rtol=0, atol=1e-6 * np.abs(actuators).max())
    np.testing.assert_allclose(np.array(power_ext), external, rtol=0, atol=1e-9 * scale)


# ---- a payload is the same mass in the platform's URDF inertial ----------------------------------
def test_a_payload_equals_the_mass_merged_into_the_platform_inertial(trimule_copy: Path) -> None:
    """The loaded TriMule's payload (on frame A, which has the platform's frame) against a URDF
    whose platform inertial holds platform + payload (combined centre of mass, parallel-axis
    inertia), no payload key: F_a and F_c of each solver agree."""
    loaded = load_description(LOADED)
    payload, platform = loaded.loads.payload, loaded.links["platform"].inertial
    T = link_placements(loaded.base_link, loaded.joints, loaded.home)
    T_pA = np.linalg.inv(T["platform"]) @ T[payload.frame]
    assert np.allclose(T_pA, np.eye(4))  # frame A is the platform frame: the payload needs no rotation
    m = platform.mass_kg + payload.mass_kg
    c = (platform.mass_kg * platform.com_m + payload.mass_kg * payload.com_m) / m

    def shifted(mass: float, com: np.ndarray, inertia: np.ndarray) -> np.ndarray:
        d = com - c
        return inertia + mass * (d @ d * np.eye(3) - np.outer(d, d))

    I = shifted(platform.mass_kg, platform.com_m, platform.inertia_com_kg_m2) + \
        shifted(payload.mass_kg, payload.com_m, payload.inertia_com_kg_m2)
    c, I, m = c.tolist(), I.tolist(), float(m)  # plain floats: repr gives every digit
    urdf = trimule_copy / "trimule.urdf"
    text = urdf.read_text()
    block = re.search(r'<link name="platform">.*?</link>', text, re.S).group(0)
    inertial = (f'<inertial><origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}" rpy="0 0 0"/><mass value="{m!r}"/>'
                f'<inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" iyy="{I[1][1]!r}" iyz="{I[1][2]!r}" '
                f'izz="{I[2][2]!r}"/></inertial>')
    urdf.write_text(text.replace(block, re.sub(r"<inertial>.*?</inertial>", inertial, block, flags=re.S)))
    merged_sidecar = trimule_copy / "trimule_loaded.yaml"
    edit(merged_sidecar, "payload:", "unused_payload:")
    text = merged_sidecar.read_text()
    merged_sidecar.write_text(re.sub(r"unused_payload:.*?\nprocess_wrench:", "process_wrench:", text, flags=re.S))
    merged = load_description(merged_sidecar)
    assert merged.loads.payload is None and merged.links["platform"].inertial.mass_kg == pytest.approx(m)
    samples = description_samples(loaded, samples=9)
    for solver in (screw.solve, pinocchio_model.solve):
        a, b = solver(loaded, samples).forces, solver(merged, samples).forces
        assert np.abs(a.F_a - solver(load_description(TRIMULE_DIR / "trimule.yaml"), samples).forces.F_a).max() > 100.0
        peak = np.abs(a.F_a).max()
        # the same physics in two parameterisations: round-off of the merge (repr digits) and solves
        np.testing.assert_allclose(a.F_a, b.F_a, rtol=0, atol=1e-9 * peak, err_msg=solver.__module__)
        np.testing.assert_allclose(a.F_c, b.F_c, rtol=0, atol=1e-9 * peak, err_msg=solver.__module__)


# ---- the sidecar's load keys: bad input is one clear line --------------------------------------
@pytest.mark.parametrize("addition,message", [
    ("payload: {frame: L1_rod, mass_kg: 2.0}\n", "not rigidly attached to the platform"),
    ("payload: {frame: A, mass_kg: -2.0}\n", "payload.mass_kg"),
    ("payload: {frame: A, mass_kg: 2.0, inertia_kg_m2: {ixx: 1.0, iyy: 0.1, izz: 0.1}}\n", "not those of a rigid body"),
    ("payload: {frame: A, mass_kg: 2.0, colour: red}\n", "unknown key 'colour'; valid keys: frame, mass_kg, com_m, inertia_kg_m2"),
    ("payload: {frame: A, mass: 2.0}\n", "payload (line 54): unknown key 'mass' (did you mean 'mass_kg'?)"),
    ("transmission: {L1_P: {lead_m_per_rev: 0.01, rotor_inertia: 1e-4}}\n", "transmission.L1_P (line 54): unknown key 'rotor_inertia' (did you mean 'rotor_inertia_kg_m2'?)"),
    ("process_wrench: {frame: A, expressed_in: world, force_N: [0, 0, 1]}\n", "process_wrench.expressed_in"),
    ("process_wrench: {frame: nowhere, force_N: [0, 0, 1]}\n", "process_wrench.frame"),
    ("process_wrench: {frame: A, csv: missing.csv}\n", "cannot read"),
    ("transmission: {L1_U1: {gear_ratio: 10}}\n", "not an actuated joint"),
    ("transmission: {L1_P: {gear_ratio: 10, lead_m_per_rev: 0.01}}\n", "exactly one of"),
])
def test_bad_load_keys_are_named(trimule_copy: Path, capsys, addition: str, message: str) -> None:
    sidecar = trimule_copy / "trimule.yaml"
    sidecar.write_text(sidecar.read_text() + addition)
    assert main(["describe", str(sidecar)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pkm-dyn: error: ") and message in err and err.count("\n") == 1, err


def test_a_csv_that_does_not_cover_the_trajectory_is_named(trimule_copy: Path, capsys) -> None:
    _wrench_csv(trimule_copy / "drill.csv", 1.0)  # the trajectory lasts 2 s
    sidecar = trimule_copy / "trimule.yaml"
    sidecar.write_text(sidecar.read_text() + "process_wrench: {frame: A, csv: drill.csv}\n")
    assert main(["validate", str(sidecar), "--samples", "3", "--quiet", "--out", str(trimule_copy / "out")]) == 2
    err = capsys.readouterr().err
    assert "drill.csv" in err and "do not cover" in err, err


def test_the_generator_writes_the_loaded_sidecar() -> None:
    assert_generated_text(LOADED.read_text(), trimule.build_loaded_sidecar(),
                          "regenerate with: python -m pkm_dyn.mechanisms.trimule urdf/trimule")
    description = load_description(LOADED)
    assert description.urdf_path == str((TRIMULE_DIR / "trimule.urdf").resolve())
    assert description.loads.process_wrench.wrench[2] == pytest.approx(-trimule.DRILL_THRUST_N)
    assert set(description.transmission) == {"L1_P", "L2_P", "L3_P"}


def test_describe_lists_the_loads(capsys) -> None:
    assert main(["describe", str(LOADED)]) == 0
    out = capsys.readouterr().out
    assert "payload: 25 kg on 'A'" in out and "process wrench on the platform at 'A' (tool axes)" in out
    assert "transmission L1_P: lead screw 0.025 m/rev" in out
