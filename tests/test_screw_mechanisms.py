"""The solver is general: on every description shipped in ``urdf/`` (the TriMule is only data)
the power balance holds along its own trajectory and the virtual joints stay at rest."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.screw import PaperAssumptions, compile_description, solve
from pkm_dyn.screw.dynamics import dynamic_bodies
from pkm_dyn.trajectory import description_samples

URDF = Path(__file__).resolve().parent.parent / "urdf"
SPECS = sorted(p for p in URDF.glob("*/*.yaml"))


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_power_balance_on_every_shipped_description(spec: Path) -> None:
    description = load_description(spec)
    if not description.trajectory:
        pytest.skip(f"{spec.name} defines no trajectory")
    if description.trajectory.get("type") == "file":
        # data with dwells: the acceleration has kinks where a move starts, and there the
        # fourth-order differences of the energy below are not exact; the same mechanism's
        # analytic trajectory (trimule.yaml) is checked, the file's own check is its F_a against
        # the analytic moves (test_trajectory_validation.py)
        pytest.skip(f"{spec.name}: a file trajectory is not smooth enough for the energy's fourth-order differences")
    samples = description_samples(description, samples=801)
    result = solve(description, samples)
    model = compile_description(description)
    bodies, inertias = dynamic_bodies(model, PaperAssumptions.none())
    f = description.dof
    kinetic = 0.5 * np.einsum("nbi,bij,nbj->n", result.body_twists_L, inertias, result.body_twists_L)
    kinetic += 0.5 * np.sum(model.armature * result.qdot[:, :f] ** 2, axis=1)
    com_K = result.body_p_K + np.einsum("nbij,bj->nbi", result.body_R_K, np.array([b.com_m for b in bodies]))
    energy = kinetic - np.einsum("nbi,b,i->n", com_K, np.array([b.mass_kg for b in bodies]), description.gravity_m_s2)
    dt = samples.time_s[1] - samples.time_s[0]
    d_energy = (-energy[4:] + 8 * energy[3:-1] - 8 * energy[1:-3] + energy[:-4]) / (12 * dt)
    # the actuators' power plus the process wrench's (docs/joint_reactions.md), zero without one
    external = np.einsum("ni,ni->n", result.external_wrench_A_K, result.platform_twist_K)
    power = (np.sum(result.forces.F_a * result.qdot[:, :f], axis=1) + external)[2:-2]
    scale = np.abs(power).max()
    assert scale > 1.0  # W: the trajectory does work
    # as in test_screw_dynamics: fourth-order differences are exact to ~1e-7 relative here
    np.testing.assert_allclose(power, d_energy, rtol=0.0, atol=1e-6 * scale)
    # qdot_c = 0 to round-off of well-conditioned 6x6 solves
    np.testing.assert_allclose(result.qdot[:, f:], 0.0, atol=1e-12)
