"""The screw solver's batched building blocks against plain, independent references: forward
kinematics against the description's own transform chain, the residual Jacobian against central
differences, the least-squares Newton step against the pseudo-inverse, condition numbers against
``np.linalg.cond``; and the stage timings of :func:`pkm_dyn.screw.solve`, blocks of the batched
Newton and many samples (both refinement rounds) against the closed-form TriMule inverse kinematics.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import link_placements as description_placements
from pkm_dyn.description import load_description
from pkm_dyn.screw import compile_description, solve
from pkm_dyn.screw import position
from pkm_dyn.screw.kinematics import GRAM_CONDITION_LIMIT, condition_numbers
from pkm_dyn.screw.position import least_squares, least_squares_one, link_placements, link_placements_one, \
    residual_jacobian, residual_jacobian_one, residual_rates, residuals, residuals_one, solve_positions
from pkm_dyn.trajectory import description_samples

from .test_screw_position import _check_closed_form

REPO = Path(__file__).resolve().parent.parent
SPECS = sorted(REPO.glob("urdf/*/*.yaml"))
IDS = [f"{p.parent.name}/{p.stem}" for p in SPECS]


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_link_placements_match_the_description_transforms(spec: Path) -> None:
    """Every link's pose from the batched, depth-grouped forward kinematics equals the
    description's link-by-link 4x4 chain (``origin @ joint motion``) at seeded random joint
    positions: both are exact to round-off, ~1e-15 for metre-sized links."""
    description = load_description(spec)
    model = compile_description(description)
    rng = np.random.default_rng(7)
    q = description.home_vector() + rng.uniform(-0.3, 0.3, (5, len(model.joint_names)))
    R, p = link_placements(model, q)
    for k in range(q.shape[0]):
        expected = description_placements(description.base_link, description.joints,
                                          dict(zip(model.joint_names, q[k])))
        for index, link in enumerate(model.link_names):
            np.testing.assert_allclose(R[k, index], expected[link][:3, :3], rtol=0, atol=1e-13, err_msg=link)
            np.testing.assert_allclose(p[k, index], expected[link][:3, 3], rtol=0, atol=1e-13, err_msg=link)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_residual_jacobian_matches_central_differences(spec: Path) -> None:
    """d(residuals)/dq from the (row link, joint) pairs against central differences of the
    residuals at solved (closed) configurations, where the weld rotation rows are exact. Step
    1e-6 rad/m: truncation ~h^2 ~1e-12, round-off ~1e-16 / h ~1e-10; 1e-7 of the largest entry
    leaves room for both and catches any wrong sign, lever or missing joint (entries ~0.1-1)."""
    description = load_description(spec)
    model = compile_description(description)
    samples = description_samples(description, samples=5)
    q = solve(description, samples, model=model).joint_positions
    R, p = link_placements(model, q)
    J = residual_jacobian(model, R, p)
    h = 1e-6
    numeric = np.empty_like(J)
    for j in range(q.shape[1]):
        step = np.zeros_like(q)
        step[:, j] = h
        plus = residuals(model, *link_placements(model, q + step), samples.position)
        minus = residuals(model, *link_placements(model, q - step), samples.position)
        numeric[:, :, j] = (plus - minus) / (2 * h)
    scale = np.abs(J).max()
    assert np.abs(J - numeric).max() <= 1e-7 * scale, np.abs(J - numeric).max() / scale


def test_residual_rates_are_the_jacobian_times_the_rates() -> None:
    """``residual_rates`` (the velocity residual check's ``d(residuals)/dq qdot`` without the
    Jacobian) equals ``residual_jacobian @ qdot`` at seeded random joint positions and rates of
    every description, point and weld closures, position and angle tasks, revolute and
    prismatic joints among them. Both sum the same products in another order: round-off,
    ~1e-16 of entries ~1-10; 1e-13 catches a wrong rate, sign, row or missing pair."""
    kinds = set()
    for spec in SPECS:
        model = compile_description(load_description(spec))
        rng = np.random.default_rng(11)
        n = len(model.joint_names)
        q = model.description.home_vector() + rng.uniform(-0.3, 0.3, (6, n))
        qdot = rng.standard_normal((6, n))
        R, p = link_placements(model, q)
        expected = (residual_jacobian(model, R, p) @ qdot[..., None])[..., 0]
        np.testing.assert_allclose(residual_rates(model, R, p, qdot), expected, rtol=0, atol=1e-13, err_msg=str(spec))
        kinds |= {"weld"} if model.rows.weld.size else set()
        kinds |= {"angle task"} if model.rows.angular_tasks else set()
        kinds |= {"prismatic"} if model.rows.any_prismatic else set()
    assert kinds == {"weld", "angle task", "prismatic"}


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_one_sample_routes_are_the_batched_ones(spec: Path) -> None:
    """The sequential pass's one-sample forward kinematics, residuals and residual Jacobian
    (Python floats; the batched functions themselves for weld closures and angle tasks) equal
    the batched functions at seeded random joint positions and targets of every description:
    the same products in the same order, so equal to round-off of the libm sine and cosine and
    of a dot product's summation order, ~1e-16 of entries ~1 (1e-14 catches a wrong term, sign,
    lever or component, which change entries by ~0.01-1)."""
    description = load_description(spec)
    model = compile_description(description)
    rng = np.random.default_rng(13)
    n = len(model.joint_names)
    targets = description_samples(description, samples=4).position
    for k in range(targets.shape[0]):
        q = description.home_vector() + rng.uniform(-0.3, 0.3, n)
        R, p = link_placements(model, q[None, :])
        R_one, p_one = link_placements_one(model, q)
        assert R_one.shape == R.shape and p_one.shape == p.shape
        np.testing.assert_allclose(R_one, R, rtol=0, atol=1e-14)
        np.testing.assert_allclose(p_one, p, rtol=0, atol=1e-14)
        x = targets[k:k + 1] + rng.uniform(-0.01, 0.01, targets[k:k + 1].shape)
        np.testing.assert_allclose(residuals_one(model, R, p, x), residuals(model, R, p, x), rtol=0, atol=1e-14)
        J = residual_jacobian(model, R, p)
        np.testing.assert_allclose(residual_jacobian_one(model, R, p), J, rtol=0, atol=1e-14 * np.abs(J).max())


def test_one_sample_routes_cover_every_kind_of_link_and_row() -> None:
    """The descriptions above give the one-sample routes revolute, prismatic, fixed and rotated
    links, and the Python-float residual rows both square and tall (redundant) Jacobians with
    revolute and prismatic pairs; the weld and angle-task descriptions the batched fallback."""
    kinds, rows = set(), set()
    for spec in SPECS:
        model = compile_description(load_description(spec))
        kinds |= {step[3] for step in model.steps} | {"prismatic" for step in model.steps if step[8] >= 0}
        scalar = position._scalar_rows(model)
        rows |= {("scalar" if scalar else "batched", "tall" if model.rows.count > len(model.joint_names) else "square")}
        if scalar and model.rows.any_prismatic:
            rows.add("scalar prismatic")
    from pkm_dyn.screw.chains import STEP_PLAIN, STEP_REVOLUTE, STEP_ROTATED
    assert kinds == {STEP_PLAIN, STEP_ROTATED, STEP_REVOLUTE, "prismatic"}
    assert {("scalar", "square"), ("scalar", "tall"), ("batched", "square"), "scalar prismatic"} <= rows


def test_least_squares_step_is_the_pseudo_inverse_solution() -> None:
    """Square (LU), tall with redundant rows (normal equations), a numerically singular matrix
    (its solution amplifies r ~1e16 times: pinv) and a near-singular one whose solution exceeds
    the limit (pinv): all equal ``pinv(J) r`` to round-off (condition numbers <= ~1e3 here:
    ~1e-13 relative), the fallbacks exactly, the other samples untouched."""
    rng = np.random.default_rng(3)
    square = rng.standard_normal((6, 5, 5)) + 3 * np.eye(5)
    r = rng.standard_normal((6, 5))
    np.testing.assert_allclose(least_squares(square, r), (np.linalg.pinv(square) @ r[..., None])[..., 0],
                               rtol=0, atol=1e-12)
    basis = rng.standard_normal((6, 4, 4)) + 3 * np.eye(4)
    tall = np.concatenate([basis, basis[:, :2] + basis[:, 2:]], axis=1)  # rows 4, 5 repeat rows 0-3's sums
    rhs = (tall @ rng.standard_normal((6, 4, 1)))[..., 0]  # consistent, as closures are at a solution
    np.testing.assert_allclose(least_squares(tall, rhs), (np.linalg.pinv(tall) @ rhs[..., None])[..., 0],
                               rtol=0, atol=1e-12)
    singular = square.copy()
    singular[2, 4] = singular[2, 3]
    x = least_squares(singular, r)
    np.testing.assert_array_equal(x[2], np.linalg.pinv(singular[2]) @ r[2])
    np.testing.assert_array_equal(x[3:], least_squares(square[3:], r[3:]))
    near = square.copy()
    near[4, 4] = near[4, 3] * (1 + 1e-13)
    x = least_squares(near, r, limit=10.0)
    np.testing.assert_array_equal(x[4], np.linalg.pinv(near[4]) @ r[4])
    np.testing.assert_allclose(x[:4], least_squares(square[:4], r[:4]), rtol=0, atol=0)


def test_least_squares_of_one_sample_is_the_batched_one() -> None:
    """``least_squares_one`` (the sequential pass's single-sample step) takes the batched
    :func:`least_squares`'s route sample by sample: square (LU), tall (normal equations), wide,
    exactly singular, near-singular above the limit and amplified past ``AMPLIFICATION_LIMIT``
    (pinv), and a non-finite J (left to the caller's checks). Same LAPACK calls on the same
    numbers: equal to the last bit (NaN where the batch gives NaN)."""
    rng = np.random.default_rng(5)
    square = rng.standard_normal((8, 5, 5)) + 3 * np.eye(5)
    r = rng.standard_normal((8, 5))
    square[1, 4] = square[1, 3]  # exactly singular: LinAlgError, pinv
    r[2] *= 1e3  # well-conditioned, its solution above the limit (not amplified)
    square[3, 4] = square[3, 3] * (1 + 1e-10)  # amplified past AMPLIFICATION_LIMIT ...
    r[3] *= 1e-15  # ... with a solution below the limit
    square[4, 0, 0] = np.inf  # non-finite: the solution as it comes
    basis = rng.standard_normal((3, 4, 4)) + 3 * np.eye(4)
    tall = np.concatenate([basis, basis[:, :2] + basis[:, 2:]], axis=1)
    rhs = rng.standard_normal((3, 6))
    wide = rng.standard_normal((2, 3, 5))
    cases = [(square, r, 10.0), (tall, rhs, np.inf), (wide, rng.standard_normal((2, 3)), np.inf)]
    with np.errstate(all="ignore"):
        for J, b, limit in cases:
            for k in range(J.shape[0]):
                one = least_squares_one(J[k], b[k], limit)
                np.testing.assert_array_equal(one, least_squares(J[k:k + 1], b[k:k + 1], limit)[0])
    for k in (1, 2, 3):  # these took the pseudo-inverse (as a stack of one, the batch's form)
        expected = (np.linalg.pinv(square[k:k + 1]) @ r[k:k + 1, :, None])[0, :, 0]
        np.testing.assert_array_equal(least_squares_one(square[k], r[k], 10.0), expected)
    x = np.linalg.solve(square[2], r[2])  # the limit's case is one, not amplified
    assert np.abs(x).max() > 10.0 and np.abs(x).max() * np.abs(square[2]).max() < 1e3 * np.abs(r[2]).max()
    assert np.abs(np.linalg.solve(square[3], r[3])).max() < 10.0  # the amplification's too


@pytest.mark.parametrize("condition", [1.0, 3.0, 1e2, 0.9 * GRAM_CONDITION_LIMIT, 1e4, 1e7, 1e12])
def test_condition_numbers_are_the_2_norm_ones(condition: float) -> None:
    """``U diag(s) V^T`` with a prescribed spread: the Gram route (up to GRAM_CONDITION_LIMIT)
    has relative error ~eps cond^2 <= 1e-10; beyond, the singular values of the matrix itself,
    as ``np.linalg.cond``; a singular matrix gives inf or a huge number as ``np.linalg.cond``."""
    rng = np.random.default_rng(int(np.log10(condition) * 10))
    U, _ = np.linalg.qr(rng.standard_normal((8, 6, 6)))
    V, _ = np.linalg.qr(rng.standard_normal((8, 6, 6)))
    s = np.geomspace(condition, 1.0, 6) * rng.uniform(0.5, 2.0)
    M = U @ (s[:, None] * np.swapaxes(V, -1, -2))
    got = condition_numbers(M.reshape(2, 4, 6, 6)).reshape(-1)
    np.testing.assert_allclose(got, np.linalg.cond(M), rtol=1e-9)
    np.testing.assert_allclose(got, condition, rtol=max(1e-6, 1e-12 * condition))  # M itself carries eps cond
    singular = M.copy()
    singular[:, :, 5] = singular[:, :, 4]
    assert np.all(condition_numbers(singular) > 1e14)


#: Matrices per stack in the tests below: past the few hundred from which a route vectorised
#: over the stack pays off (the screw solver hands ``condition_numbers`` 2048..4096 at a time),
#: few enough to keep each test well under a second.
STACK = 1200
#: Round-off of a 2-norm condition number through the Gram matrix ``M^T M``: forming it and
#: its eigenvalues each err by a few eps ||M||^2, so lambda_min by ~10 eps lambda_max and the
#: condition number (a square root) by ~5 eps cond^2 relative (measured: <= 2 eps cond^2 for the
#: LAPACK route on 60000 random matrices); 16 leaves a factor 3 and stays orders below the errors
#: these tests are after (a wrong, swapped or unconverged eigenvalue: off by a gap between
#: eigenvalues, >= 1e-9 relative in the clustered stack, or by the eigenvalue itself).
GRAM_ROUND_OFF = 16.0 * np.finfo(float).eps
#: ... plus the error of ``np.linalg.cond`` itself and of the prescribed spectrum: ~eps cond
#: relative (the SVD of M), a few eps for cond ~ 1.
SVD_ROUND_OFF = 8.0 * np.finfo(float).eps


def _with_singular_values(rng: np.random.Generator, values: np.ndarray) -> np.ndarray:
    """Matrices ``U diag(s) V^T`` (N, m, m) with random orthogonal U, V and singular values
    ``values`` (N, m), in SI-like magnitudes (scaled by up to 1e2 either way)."""
    n, m = values.shape
    U, _ = np.linalg.qr(rng.standard_normal((n, m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, m, m)))
    scale = 10.0 ** rng.uniform(-2.0, 2.0, (n, 1))
    return U @ ((values * scale)[:, :, None] * np.swapaxes(V, -1, -2))


def _assert_gram_accuracy(got: np.ndarray, M: np.ndarray) -> None:
    """``got`` is ``np.linalg.cond(M)`` to the Gram route's round-off where that is at most
    GRAM_CONDITION_LIMIT, and exactly it (the singular values themselves) beyond."""
    expected = np.linalg.cond(M)
    gram = expected <= 0.5 * GRAM_CONDITION_LIMIT  # far enough from the limit to be on that route
    tolerance = GRAM_ROUND_OFF * expected[gram] ** 2 + SVD_ROUND_OFF * expected[gram]
    error = np.abs(got[gram] / expected[gram] - 1.0)
    assert np.all(error <= tolerance), (error / tolerance).max()
    beyond = expected >= 2.0 * GRAM_CONDITION_LIMIT
    np.testing.assert_array_equal(got[beyond], expected[beyond])


@pytest.mark.parametrize("kind", ["random", "spread", "repeated", "clustered", "pairs", "ill"])
def test_condition_numbers_of_long_stacks(kind: str) -> None:
    """Long stacks against ``np.linalg.cond``: random Gaussian matrices (condition numbers
    mostly 10..1e3, ~1 % beyond); prescribed spectra spread geometrically
    over 1..1e3; exactly repeated singular values (a pair and a triple; the TriMule's task
    matrices have pairs), two clusters of three 1e-9 relative wide; pairs 1e-2 apart (the
    TriMule's limb Jacobians have such); and 1e2..1e12 (most beyond GRAM_CONDITION_LIMIT, from the
    singular values)."""
    rng = np.random.default_rng(["random", "spread", "repeated", "clustered", "pairs", "ill"].index(kind))
    if kind == "random":
        M = rng.standard_normal((STACK, 6, 6))
    else:
        if kind == "spread":
            top = 10.0 ** rng.uniform(0.0, 3.0, STACK)
            values = top[:, None] ** np.linspace(1.0, 0.0, 6)[None]
        elif kind == "repeated":
            values = np.repeat(rng.uniform(1.0, 30.0, (STACK, 3)), [2, 1, 3], axis=1)
        elif kind == "clustered":
            values = rng.uniform(1.0, 30.0, (STACK, 1)) * (1.0 + 1e-9 * rng.uniform(-1.0, 1.0, (STACK, 6)))
            values[:, 3:] *= rng.uniform(2.0, 20.0, (STACK, 1))
        elif kind == "pairs":
            values = np.repeat(rng.uniform(1.0, 10.0, (STACK, 3)), 2, axis=1)
            values[:, 1::2] *= 1.0 + rng.uniform(-1e-2, 1e-2, (STACK, 3))
        else:
            top = 10.0 ** rng.uniform(2.0, 12.0, STACK)
            values = top[:, None] ** rng.permutation(np.linspace(1.0, 0.0, 6))[None]
        M = _with_singular_values(rng, values)
    _assert_gram_accuracy(condition_numbers(M), M)


def test_condition_numbers_of_orthogonal_and_scaled_stacks() -> None:
    """Orthogonal matrices (all singular values 1, the Gram matrix I to round-off: cond 1 to
    ~eps, the worst case of a repeated eigenvalue), their multiples, and well-conditioned
    matrices scaled by 1e100 and 1e-100 (the condition number is scale-free; the Gram matrix's
    entries stay normal floats)."""
    rng = np.random.default_rng(11)
    Q, _ = np.linalg.qr(rng.standard_normal((STACK, 6, 6)))
    Q *= 10.0 ** rng.uniform(-3.0, 3.0, (STACK, 1, 1))
    got = condition_numbers(Q)
    # I + E with |E| ~ a few eps: eigenvalues 1 +- |E|, so cond 1 + O(eps)
    assert np.all(np.abs(got - 1.0) <= 16.0 * np.finfo(float).eps), np.abs(got - 1.0).max()
    np.testing.assert_array_equal(condition_numbers(np.broadcast_to(np.eye(6), (STACK, 6, 6))), 1.0)
    M = rng.standard_normal((STACK, 6, 6))
    for scale in (1e100, 1e-100):
        _assert_gram_accuracy(condition_numbers(M * scale), M * scale)


def test_condition_numbers_of_singular_and_non_finite_matrices() -> None:
    """Singular matrices (a repeated column; the zero matrix) give inf or a number past 1e14 as
    ``np.linalg.cond`` does, matrices with an inf entry inf, a NaN entry the ``LinAlgError`` of
    ``np.linalg.cond``, mixed into a long stack of regular ones, whose condition numbers do not
    change; shapes (..., m, m) come back as (...), an empty stack as an empty array, 3x3
    matrices as well as 6x6."""
    rng = np.random.default_rng(12)
    M = rng.standard_normal((STACK, 6, 6))
    regular = condition_numbers(M)
    _assert_gram_accuracy(regular, M)
    mixed = M.copy()
    mixed[::7, :, 5] = mixed[::7, :, 2]  # exactly singular
    mixed[3::7] = 0.0
    mixed[5::7, 1, 4] = np.inf
    mixed[6::7, 2, 2] = -np.inf
    got = condition_numbers(mixed.reshape(STACK // 4, 4, 6, 6))
    assert got.shape == (STACK // 4, 4)
    got = got.reshape(-1)
    assert np.all(got[::7] > 1e14) and np.all(got[3::7] == np.inf)
    assert np.all(got[5::7] == np.inf) and np.all(got[6::7] == np.inf)
    same = np.ones(STACK, dtype=bool)
    for start in (0, 3, 5, 6):
        same[start::7] = False
    np.testing.assert_array_equal(got[same], regular[same])  # each matrix on its own
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        np.testing.assert_array_equal(got[::7], np.linalg.cond(mixed[::7]))
    mixed[1, 0, 0] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        condition_numbers(mixed)
    assert condition_numbers(np.zeros((0, 6, 6))).shape == (0,)
    small = rng.standard_normal((STACK, 3, 3))
    _assert_gram_accuracy(condition_numbers(small), small)


def test_stage_seconds_are_filled_and_change_nothing() -> None:
    description = load_description(REPO / "urdf" / "trimule" / "trimule.yaml")
    model = compile_description(description)
    samples = description_samples(description, samples=40)
    plain = solve(description, samples, model=model)
    seconds = {"positions": 1.0}  # added to, not replaced
    timed = solve(description, samples, model=model, stage_seconds=seconds)
    assert set(seconds) == {"positions", "kinematics", "dynamics"}
    assert seconds["positions"] > 1.0 and seconds["kinematics"] > 0.0 and seconds["dynamics"] > 0.0
    for name in ("joint_positions", "condition_W", "body_twists_L", "closure_residual"):
        np.testing.assert_array_equal(getattr(timed, name), getattr(plain, name))
    np.testing.assert_array_equal(timed.forces.F_a, plain.forces.F_a)
    np.testing.assert_array_equal(timed.forces.F_c, plain.forces.F_c)
    np.testing.assert_array_equal(timed.reactions.wrench_K, plain.reactions.wrench_K)


@pytest.mark.parametrize("variant", ["trimule", "trimule_shared_frame"])
def test_many_samples_match_closed_form(variant: str) -> None:
    """2,000 samples: several Newton blocks and both refinement rounds (anchors, then one-step
    samples), square and tall (redundant closure rows) Jacobians, against the closed form."""
    description = load_description(REPO / "urdf" / "trimule" / f"{variant}.yaml")
    samples = description_samples(description, samples=2000)
    q = solve_positions(compile_description(description), samples)
    _check_closed_form(description, q, samples.position)


def test_newton_blocks_do_not_change_the_positions(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each sample's Newton iteration is independent of the others': blocks of NEWTON_BLOCK
    samples give the positions of one block of all of them, to round-off (~1e-15)."""
    description = load_description(REPO / "urdf" / "trimule" / "trimule.yaml")
    model = compile_description(description)
    samples = description_samples(description, samples=1500)
    blocked = solve_positions(model, samples)
    monkeypatch.setattr(position, "NEWTON_BLOCK", 10**9)
    whole = solve_positions(model, samples)
    np.testing.assert_allclose(blocked, whole, rtol=0, atol=1e-13)


def test_blocks_raise_the_error_of_one_block(monkeypatch: pytest.MonkeyPatch) -> None:
    """A trajectory of several BLOCK_SAMPLES blocks that reaches a (artificially) singular pose:
    the error (its class, sample, time and message) is the one the unblocked run raises, and a
    trajectory without error gives the unblocked results to round-off (the indeterminacy
    statement from the whole trajectory)."""
    from pkm_dyn.errors import SingularityError
    from pkm_dyn.screw import solver
    from pkm_dyn.trajectory import CycloidalLissajous

    from pkm_dyn.mechanisms.trimule import home_position

    description = load_description(REPO / "urdf" / "trimule" / "trimule.yaml")
    model = compile_description(description)
    home = home_position()
    step = np.array([0.0, 0.1, 0.0])  # rest to rest along +y, where W's condition grows (6.5 -> 7.7)
    path = CycloidalLissajous(center=home + step, amplitude=step, multiplier=np.full(3, 0.5),
                              phase_rad=np.full(3, -np.pi / 2), duration_s=1.0)
    samples = path.evaluate(np.linspace(0.0, 1.0, 2500))
    block = solver.BLOCK_SAMPLES
    blocked = solve(description, samples, model=model)
    bound = 0.5 * (blocked.condition_W[0] + blocked.condition_W.max())
    with pytest.raises(SingularityError) as in_blocks:
        solve(description, samples, model=model, max_condition_number=bound)
    monkeypatch.setattr(solver, "BLOCK_SAMPLES", 10**9)
    whole = solve(description, samples, model=model)
    with pytest.raises(SingularityError) as at_once:
        solve(description, samples, model=model, max_condition_number=bound)
    assert in_blocks.value.sample > block  # met in a later block than the first
    assert (type(in_blocks.value), in_blocks.value.sample, in_blocks.value.time_s, str(in_blocks.value)) == (
        type(at_once.value), at_once.value.sample, at_once.value.time_s, str(at_once.value))
    for name in ("joint_positions", "condition_W", "condition_J", "body_twists_L", "platform_balance_residual"):
        np.testing.assert_allclose(getattr(blocked, name), getattr(whole, name), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(blocked.forces.F_a, whole.forces.F_a, rtol=1e-13, atol=1e-9)
    np.testing.assert_allclose(blocked.reactions.wrench_K, whole.reactions.wrench_K, rtol=1e-13, atol=1e-9)
    assert blocked.reactions.indeterminate == whole.reactions.indeterminate
    assert (blocked.indeterminate_constraints, blocked.indeterminacy_note) == (
        whole.indeterminate_constraints, whole.indeterminacy_note)


def test_per_body_inertial_wrench_is_the_broadcast_one() -> None:
    """Eq. (6) for B bodies' inertias (B, 6, 6) against stacked samples (N, B, 6) (one (N, 6) x
    (6, 6) product per body) equals it body by body through the broadcasting route (one
    inertia against (N, 6)): the same sums in BLAS's order instead of the loop's, round-off
    ~1e-16 relative of entries ~1-10 (1e-13 catches a transposed inertia or a swapped body)."""
    from pkm_dyn.screw.algebra import spatial_inertia
    from pkm_dyn.screw.dynamics import inertial_wrench

    rng = np.random.default_rng(17)
    inertias = np.array([spatial_inertia(rng.uniform(0.5, 5.0), rng.uniform(-0.2, 0.2, 3), np.diag(rng.uniform(0.1, 1, 3))
                                         + 0.01 * rng.standard_normal((3, 3))) for _ in range(4)])
    twist, accelerator = rng.standard_normal((2, 50, 4, 6))
    stacked = inertial_wrench(inertias, twist, accelerator)
    for b in range(4):
        np.testing.assert_allclose(stacked[:, b], inertial_wrench(inertias[b], twist[:, b], accelerator[:, b]),
                                   rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("rows", [1, 2])
def test_rows_times_is_the_matrix_product(rows: int) -> None:
    """``rows_times`` (component by component) equals ``rows @ matrix`` on stacks of 3x3
    matrices, the rows' stack broadcast against the matrices' (a single sample's rows against
    many matrices too): the same three products per entry, round-off ~1e-16 of entries ~1
    (1e-14 catches a transposed matrix or a swapped component)."""
    from pkm_dyn.screw.algebra import rows_times

    rng = np.random.default_rng(19)
    x = rng.standard_normal((7, 5, rows, 3))
    M = rng.standard_normal((7, 5, 3, 3))
    np.testing.assert_allclose(rows_times(x, M), x @ M, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rows_times(x[:1, :1], M), x[:1, :1] @ M, rtol=0, atol=1e-14)
    np.testing.assert_allclose(rows_times(x, np.swapaxes(M, -1, -2)), x @ np.swapaxes(M, -1, -2), rtol=0, atol=1e-14)


def test_condition_numbers_leave_only_the_ill_conditioned_to_the_svd(monkeypatch: pytest.MonkeyPatch) -> None:
    """The singular values (``np.linalg.cond``, the slow route) are computed for the matrices
    past GRAM_CONDITION_LIMIT and for no others: a well-conditioned long stack never reaches them,
    an ill-conditioned matrix in it does."""
    cond = np.linalg.cond
    sizes = []

    def counting(matrices: np.ndarray) -> np.ndarray:
        sizes.append(np.asarray(matrices).reshape(-1, 6, 6).shape[0])
        return cond(matrices)

    monkeypatch.setattr(np.linalg, "cond", counting)
    rng = np.random.default_rng(13)
    M = _with_singular_values(rng, 10.0 ** rng.uniform(0.0, 2.0, (STACK, 6)))  # cond <= 100
    condition_numbers(M)
    assert sizes == []
    M[17] = _with_singular_values(rng, np.geomspace(1e6, 1.0, 6)[None])[0]
    condition_numbers(M)
    assert sizes == [1]
