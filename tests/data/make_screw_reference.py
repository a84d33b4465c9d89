"""Write tests/data/screw_reference.npz: the screw solver's results on every shipped description.

Run from the repository root: ``python tests/data/make_screw_reference.py``. The file records the
commit it was generated at (``commit``) so that the reference's origin is known; it is the
solver as it was before the batched rewrite of its kinematics (docs/method.md), and
tests/test_screw_reference.py checks the current solver against it.

For every ``urdf/*/*.yaml``: ``REFERENCE_SAMPLES`` samples of the description's own trajectory,
no simplifications; stored per description (key prefix ``<folder>/<stem>:``): the tree joint
positions q [rad, m], F_a, F_c [N, N m], condition_W, condition_J, body_twists_L [m/s, rad/s]
and the joint reactions (wrench_K [N, N m]); the last two at every ``WIDE_STRIDE``-th sample.
Also the TriMule under the paper's simplifications
and through ``solve_joint_state`` (from the solved joint state), the other entry point.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent.parent
sys.path.insert(0, str(REPO))

from pkm_dyn import screw  # noqa: E402
from pkm_dyn.description import load_description  # noqa: E402
from pkm_dyn.trajectory import description_samples  # noqa: E402

#: Samples per description: enough to cover each trajectory's range (the batched Newton, the
#: coarse continuation and the Hermite seeds all run), small enough for a < 1 MB file.
REFERENCE_SAMPLES = 150
#: The per-body and per-joint arrays (body twists, reactions) are kept at every
#: ``WIDE_STRIDE``-th sample only, to keep the file under 1 MB; q, F and the conditions at all.
WIDE_STRIDE = 4
OUT = Path(__file__).resolve().parent / "screw_reference.npz"


def _store(data: dict, key: str, result) -> None:
    data[f"{key}:joint_positions"] = result.joint_positions
    data[f"{key}:F_a"] = result.forces.F_a
    data[f"{key}:F_c"] = result.forces.F_c
    data[f"{key}:condition_W"] = result.condition_W
    data[f"{key}:condition_J"] = result.condition_J
    data[f"{key}:body_twists_L"] = result.body_twists_L[::WIDE_STRIDE]
    data[f"{key}:reactions_wrench_K"] = result.reactions.wrench_K[::WIDE_STRIDE]


def main() -> None:
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True,
                            check=True).stdout.strip()
    data: dict[str, np.ndarray] = {"commit": np.array(commit), "samples": np.array(REFERENCE_SAMPLES),
                                   "wide_stride": np.array(WIDE_STRIDE)}
    names = []
    for spec in sorted(REPO.glob("urdf/*/*.yaml")):
        key = f"{spec.parent.name}/{spec.stem}"
        description = load_description(spec)
        samples = description_samples(description, samples=REFERENCE_SAMPLES)
        result = screw.solve(description, samples)
        _store(data, key, result)
        data[f"{key}:time_s"] = samples.time_s
        names.append(key)
        if key == "trimule/trimule":
            paper = screw.solve(description, samples, assumptions=screw.PaperAssumptions.paper())
            _store(data, f"{key}@paper", paper)
            names.append(f"{key}@paper")
            joint = screw.solve_joint_state(description, result.joint_positions, result.joint_velocities,
                                            result.joint_accelerations, time_s=samples.time_s)
            _store(data, f"{key}@joint_state", joint)
            data[f"{key}@joint_state:joint_velocities"] = result.joint_velocities
            data[f"{key}@joint_state:joint_accelerations"] = result.joint_accelerations
            names.append(f"{key}@joint_state")
        print(key, flush=True)
    data["cases"] = np.array(names)
    np.savez_compressed(OUT, **data)
    print(f"{OUT}: {OUT.stat().st_size / 1e3:.0f} kB at commit {commit}")


if __name__ == "__main__":
    main()
