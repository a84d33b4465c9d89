"""Joint reactions of the screw solver, checked without the Pinocchio model on every shipped
description: axis projections are the joints' generalised forces, every body balances, the
platform balances the limbs' wrenches, and the shared-frame TriMule's indeterminate reactions are
the ones its loops make indeterminate."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.screw import compile_description, solve
from pkm_dyn.screw.dynamics import PaperAssumptions, dynamic_bodies, gravity_wrench, inertial_wrench
from pkm_dyn.screw.position import link_placements
from pkm_dyn.trajectory import description_samples

from .reaction_checks import axis_projection_errors, body_balance_residuals, scale

REPO = Path(__file__).resolve().parent.parent
SPECS = sorted(REPO.glob("urdf/*/*.yaml"))
#: round-off of 6x6 solves (condition numbers < 40 on the shipped descriptions) on forces of
#: ~1e3 N and moments summed over a handful of bodies: ~1e-12 of the largest reaction; 1e-10 of
#: it leaves margin and fails any missing term (a body's weight is ~1e-2 of it).
REL_TOL = 1e-10


@pytest.fixture(scope="module", params=SPECS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def solved(request):
    description = load_description(request.param)
    samples = description_samples(description, samples=7)
    return description, solve(description, samples)


def test_reaction_on_the_motion_axis_is_the_joint_force(solved) -> None:
    description, result = solved
    model = compile_description(description)
    # what the joint transmits: F_a less the armature's share
    transmitted = result.forces.F_a - model.armature * result.qddot[:, :description.dof]
    errors = axis_projection_errors(description, result.reactions, transmitted)
    tol = REL_TOL * scale(result.reactions)
    bad = {name: float(np.abs(e).max()) for name, e in errors.items() if np.abs(e).max() > tol}
    assert not bad, f"projections off by more than {tol:.1e}: {bad}"
    assert any(rj.actuated for rj in result.reactions.joints)


def test_every_body_balances(solved) -> None:
    """Reactions + the body's own inertial and gravity wrench (Eqs. 6-7, from the solver's body
    twists and accelerators) + the process wrench on the platform = 0, about O in K."""
    description, result = solved
    model = compile_description(description)
    bodies, inertias = dynamic_bodies(model, PaperAssumptions.none())
    applied: dict[str, np.ndarray] = {}
    for b, (body, inertia) in enumerate(zip(bodies, inertias)):
        wrench_L = inertial_wrench(inertia, result.body_twists_L[:, b], result.body_accelerators_L[:, b]) + \
            gravity_wrench(body, result.body_R_K[:, b], description.gravity_m_s2)
        R, p = result.body_R_K[:, b], result.body_p_K[:, b]
        f = np.einsum("nij,nj->ni", R, wrench_L[:, :3])
        m = np.einsum("nij,nj->ni", R, wrench_L[:, 3:]) + np.cross(p, f)
        rigid = description.body_of(model.link_names[body.link_index])
        applied[rigid] = applied.get(rigid, 0.0) + np.concatenate([f, m], axis=-1)
    _, p = link_placements(model, result.joint_positions)
    A = p[:, model.reference_link]
    external = result.external_wrench_A_K
    platform = description.body_of(description.platform_link)
    applied[platform] = applied[platform] + np.concatenate(
        [external[:, :3], external[:, 3:] + np.cross(A, external[:, :3])], axis=-1)
    residuals = body_balance_residuals(description, result.reactions, applied)
    tol = REL_TOL * scale(result.reactions) * 10.0  # moments about O: lever arms up to ~2 m
    bad = {body: float(np.abs(r).max()) for body, r in residuals.items() if np.abs(r).max() > tol}
    assert not bad, f"bodies out of balance by more than {tol:.1e}: {bad}"
    assert platform in residuals and len(residuals) >= 4


def test_limbs_balance_the_platform(solved) -> None:
    description, result = solved
    assert result.platform_balance_residual.max() < REL_TOL * scale(result.reactions)


def test_shared_frame_flags_the_loop_through_the_rotary_frame() -> None:
    """Limbs 2 and 3 hang from the rotary frame: the loops rotary frame - L_i_R - cylinder - rod -
    S_i - platform - P4 - sleeve - R2 carry a self-equilibrated load; R1 and limb 1 lie outside
    them. F_c's Mc and Fs2 depend on it too (the sidecar's note)."""
    description = load_description(REPO / "urdf" / "trimule" / "trimule_shared_frame.yaml")
    result = solve(description, description_samples(description, samples=3))
    assert set(result.reactions.indeterminate) == {"L2_R", "L2_P", "S2", "L3_R", "L3_P", "S3", "R2", "P4"}
    assert result.reactions.indeterminate_constraints == ("Mc", "Fs2")
    paper = load_description(REPO / "urdf" / "trimule" / "trimule.yaml")
    assert solve(paper, description_samples(paper, samples=3)).reactions.indeterminate == ()
