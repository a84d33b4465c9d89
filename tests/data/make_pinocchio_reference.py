"""Write ``tests/data/pinocchio_reference.npz``: the Pinocchio closed-loop solver's results on every
shipped description, the reference ``tests/test_pinocchio_reference.py`` holds the solver to.

Run from the repository root: ``python tests/data/make_pinocchio_reference.py``. For each
description of :func:`pkm_dyn.description.catalog.shipped_descriptions`, :data:`SAMPLES` samples
of its own trajectory (``description_samples``) are solved by ``pinocchio_model.solve`` and
stored under ``NAME/KEY``: ``q``, ``v``, ``a`` (tree motion [rad, m; /s; /s^2]), ``F_a``, ``F_c``
[N, N m], ``lambda`` (closure forces [N, N m]), ``reaction_K`` (every real joint's reaction in
K [N, N m], at every :data:`REACTION_STRIDE`-th sample: shape (ceil(N / stride), J, 6)), the labels of the indeterminate closure rows, F_c components and
joint reactions, and the sample times. ``commit`` records the commit of the solver that wrote
the file (generated before the solver was restructured for speed, so the test compares the
restructured solver with the per-sample original).

Regenerate only on purpose (a deliberate change of the results), and say why in the commit.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
if __package__ in (None, ""):
    sys.path.insert(0, str(REPO))

from pkm_dyn import pinocchio_model  # noqa: E402
from pkm_dyn.description import load_description  # noqa: E402
from pkm_dyn.description.catalog import shipped_descriptions  # noqa: E402
from pkm_dyn.trajectory import description_samples  # noqa: E402

#: samples per description: enough to cover each default trajectory (coarser than the 101-1001
#: the tests use, so the Newton warm start and its continuation are exercised as well) while
#: keeping the file near 1 MB
SAMPLES = 150
#: reactions are stored at every third sample only: they are most of the file (J joints x 6 per
#: sample) and are computed by the same code at every sample, from the F_a / lambda stored at all
REACTION_STRIDE = 3
OUTPUT = HERE / "pinocchio_reference.npz"


def reference_arrays() -> dict[str, np.ndarray]:
    """Every stored array, keyed ``NAME/KEY`` (see the module docstring)."""
    arrays: dict[str, np.ndarray] = {}
    for name, entry in sorted(shipped_descriptions().items()):
        description = load_description(entry.sidecar)
        result = pinocchio_model.solve(description, description_samples(description, samples=SAMPLES))
        reactions = result.reactions
        assert reactions is not None
        values = {
            "time_s": result.time_s, "q": result.q, "v": result.v, "a": result.a, "F_a": result.F_a,
            "F_c": result.F_c, "lambda": result.lambda_, "reaction_K": reactions.wrench_K[::REACTION_STRIDE],
            "indeterminate": np.array(result.indeterminate, dtype=str),
            "indeterminate_constraints": np.array(result.indeterminate_constraints, dtype=str),
            "indeterminate_reactions": np.array(reactions.indeterminate, dtype=str),
            "reaction_names": np.array(reactions.names, dtype=str),
        }
        arrays.update({f"{name}/{key}": value for key, value in values.items()})
    return arrays


def main() -> int:
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "pkm_dyn"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.strip()
    arrays = reference_arrays()
    arrays["commit"] = np.array(commit + (" (pkm_dyn modified)" if dirty else ""))
    arrays["samples"], arrays["reaction_stride"] = np.array(SAMPLES), np.array(REACTION_STRIDE)
    with OUTPUT.open("wb") as handle:
        np.savez_compressed(handle, **arrays)
    print(f"{OUTPUT.relative_to(REPO)}: {len(arrays)} arrays, {OUTPUT.stat().st_size / 1e6:.2f} MB, commit {arrays['commit']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
