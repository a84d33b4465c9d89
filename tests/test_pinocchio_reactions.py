"""Joint reactions of the Pinocchio model, checked without the screw solver on every shipped
description: axis projections are the joints' generalised forces (S^T f = tau - armature a),
every body balances its own inertial, gravity and external wrench (from Pinocchio's body motion,
not from data.f), and the shared-frame TriMule's reactions that depend on lambda's choice are
flagged."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.pinocchio_model import build_closed_loop_model, solve_model
from pkm_dyn.trajectory import description_samples

from .reaction_checks import axis_projection_errors, body_balance_residuals, scale

REPO = Path(__file__).resolve().parent.parent
SPECS = sorted(REPO.glob("urdf/*/*.yaml"))
#: round-off of the KKT solve (condition numbers < 40) and of rnea on forces of ~1e3 N: ~1e-12
#: of the largest reaction; 1e-10 of it leaves margin and fails any missing load (a body's
#: weight is ~1e-2 of it).
REL_TOL = 1e-10


@pytest.fixture(scope="module", params=SPECS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def solved(request):
    description = load_description(request.param)
    clm = build_closed_loop_model(description)
    return description, clm, solve_model(clm, description_samples(description, samples=7))


def test_reaction_on_the_motion_axis_is_the_joint_force(solved) -> None:
    description, clm, result = solved
    armature = clm.model.armature[clm.actuated_v]
    transmitted = result.F_a - armature * result.a[:, clm.actuated_v]
    errors = axis_projection_errors(description, result.reactions, transmitted)
    tol = REL_TOL * scale(result.reactions)
    bad = {name: float(np.abs(e).max()) for name, e in errors.items() if np.abs(e).max() > tol}
    assert not bad, f"projections off by more than {tol:.1e}: {bad}"


def test_every_body_balances(solved) -> None:
    """Reactions + each joint body's applied wrench -(I a_gf + v x* I v) (its own inertia, the
    payload included, from forwardKinematics(q, v, a)) + the process wrench = 0, about O in K."""
    description, clm, result = solved
    model, data = clm.model, clm.model.createData()
    g = np.asarray(description.gravity_m_s2)
    process = description.loads.process_wrench
    wrench_process = process.sample(result.time_s) if process is not None else None
    applied: dict[str, list[np.ndarray]] = {}
    for k in range(result.time_s.shape[0]):
        pin.forwardKinematics(model, data, result.q[k], result.v[k], result.a[k])
        pin.updateFramePlacements(model, data)
        for name in clm.joint_names:
            jid = clm.joint_ids[name]
            oMi, inertia, v = data.oMi[jid], model.inertias[jid], data.v[jid]
            a_gf = data.a[jid] - pin.Motion(oMi.rotation.T @ g, np.zeros(3))
            needed = inertia * a_gf + v.cross(inertia * v)
            wrench = oMi.act(-needed).vector
            if process is not None and description.body_of(process.frame) == description.joints[name].child:
                oMf = data.oMf[model.getFrameId(process.frame)]
                f, m = wrench_process[k, :3], wrench_process[k, 3:]
                if process.expressed_in == "tool":
                    f, m = oMf.rotation @ f, oMf.rotation @ m
                wrench = wrench + np.concatenate([f, m + np.cross(oMf.translation, f)])
            applied.setdefault(description.joints[name].child, []).append(wrench)
    residuals = body_balance_residuals(description, result.reactions, {b: np.array(w) for b, w in applied.items()})
    tol = REL_TOL * scale(result.reactions) * 10.0  # moments about O: lever arms up to ~2 m
    bad = {body: float(np.abs(r).max()) for body, r in residuals.items() if np.abs(r).max() > tol}
    assert not bad, f"bodies out of balance by more than {tol:.1e}: {bad}"


def test_shared_frame_flags_the_loop_through_the_rotary_frame() -> None:
    description = load_description(REPO / "urdf" / "trimule" / "trimule_shared_frame.yaml")
    clm = build_closed_loop_model(description)
    result = solve_model(clm, description_samples(description, samples=3))
    assert set(result.reactions.indeterminate) == {"L2_R", "L2_P", "S2", "L3_R", "L3_P", "S3", "R2", "P4"}
    paper = load_description(REPO / "urdf" / "trimule" / "trimule.yaml")
    assert solve_model(build_closed_loop_model(paper), description_samples(paper, samples=3)).reactions.indeterminate == ()
