r"""The Pinocchio closed-loop model of a description: URDF spanning tree plus loop closures.

``pin.buildModelFromXML`` of the description's URDF text (the text its reader parsed, a xacro
file's compiled output) gives the spanning tree; each sidecar closure becomes a
``PointAnchorConstraintModel`` (``point``: 3 rows, the two frame origins coincide) or a
``FrameAnchorConstraintModel`` (``weld``: 6 rows, the two frames coincide). Gravity and the
reflected rotor / lead-screw inertia (``model.armature``) come from the description, not from
Pinocchio's defaults; a sidecar payload is appended to the inertia of its frame's joint. Everything is looked up by name: Pinocchio's joint order is a depth-first
walk that need not match the description's ``joint_order``.

Conventions (``docs/method.md``):

* ``constraint_position_error`` of closure c is frame2's origin relative to frame1's, in frame1
  axes [m] (point), or ``log6(c1Mc2)`` [m, rad] (weld);
* the closure force ``lambda_c`` (rows of ``M a + h = S F_a + J^T lambda``) is the force [N]
  (weld: force [N] and moment [N m]) that the limb side (frame1's body) applies on the platform
  side (frame2's body), in frame1 axes, at frame2's origin.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from ..description import Description
from ..description.loader import HOME_CLOSURE_TOL
from ..errors import DescriptionError

#: Relative singular-value threshold for the rank of the closure Jacobian [-]. At a closed
#: configuration a structurally redundant closure row gives a singular value of round-off size
#: (the shared-frame TriMule's two: 4e-17 and 8e-17 of the largest); the smallest genuine one
#: at the shipped homes is 0.07 (exechon) to 0.47 (tricept) of the largest (0.40 for the TriMule
#: paper model), and falls towards zero only at a singular pose. 1e-9 sits between the two with many decades of margin each way. It
#: presumes a closed configuration: at an open one a redundant row's singular value is of the
#: size of the gap, which is why the home is checked closed first (HOME_CLOSED_TOL).
RANK_RTOL = 1e-9

#: Newton tolerance when closing the home configuration (closures only) [m, rad]: well below the
#: closure position floor (1e-12 m) and above the round-off of positions of order 1 m (~1e-16).
HOME_NEWTON_TOL = 1e-14
#: Newton iterations when closing the home: from a home within the loader's 1e-6 m it converges
#: quadratically in 2-3; more means a closure that cannot close (reported by close_home).
HOME_NEWTON_MAX_ITERATIONS = 20
#: The refined home must close every closure row to this [m, rad] before rank and mobility are
#: computed there: the closure position floor every trajectory sample meets. The loader's own
#: home check is loose on purpose (``HOME_CLOSURE_TOL``, 1e-6 m, for hand-typed homes), so a home it accepts may still sit
#: where Newton cannot close the loops (a gap along a redundant, unmovable direction); rank and
#: mobility at such an open configuration would describe no assembled mechanism.
HOME_CLOSED_TOL = 1e-12

WrenchSource = Literal["tree", "closure"]


@dataclass(frozen=True, eq=False)
class ClosureSpec:
    """One loop closure of the Pinocchio model.

    Attributes:
        name: the sidecar's closure name.
        type: ``point`` (3 rows) or ``weld`` (6 rows).
        joint1_id, joint2_id: Pinocchio joints carrying frame1 (limb side) and frame2 (platform
            side).
        rows: the closure's rows in the stacked closure Jacobian / lambda.
        labels: one label per row (``S1.fx`` ...): components in frame1 axes.
        units: one unit per row of lambda (``N`` or ``N m``).
    """

    name: str
    type: str
    joint1_id: int
    joint2_id: int
    rows: slice
    labels: tuple[str, ...]
    units: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class VirtualJointSpec:
    """One virtual joint (one F_c entry) in Pinocchio terms.

    Attributes:
        name: virtual joint name (the F_c column).
        type: ``revolute`` or ``prismatic``.
        frame_id: Pinocchio frame of the link whose frame carries axis and point.
        axis: unit axis in that link's frame.
        point_m: a point of the axis in that link's frame [m].
        source: ``tree`` when its limb reaches the platform through the tree (its wrench on the
            platform is the platform's parent joint wrench ``data.f``), ``closure`` when its
            limb is joined to the platform by a closure (the wrench is that closure's force).
        closure_index: index into :attr:`ClosedLoopModel.closures` for ``closure`` sources.
    """

    name: str
    type: str
    frame_id: int
    axis: np.ndarray
    point_m: np.ndarray
    source: WrenchSource
    closure_index: int | None


@dataclass(frozen=True, eq=False)
class ClosedLoopModel:
    """A description turned into a Pinocchio model with loop-closure constraint models.

    Attributes:
        description: the description it was built from.
        model: the spanning-tree ``pin.Model`` (gravity and armature set from the description).
        constraint_models: the closures as a ``pin.StdVec_ConstraintModel`` (for
            ``getConstraintsJacobian``), in the order of :attr:`closures`.
        closures: one :class:`ClosureSpec` per closure, in the sidecar's order.
        closure_rows: m, total closure rows (3 per point, 6 per weld).
        joint_names: moving tree joints in Pinocchio's order.
        joint_ids: joint name -> Pinocchio joint id.
        q_names, v_names: one label per configuration / velocity coordinate (a continuous joint
            has ``name.cos``, ``name.sin``).
        v_units: unit of each velocity coordinate's position (``rad`` or ``m``).
        actuated_v: velocity indices of the actuated joints, in F_a order.
        selection: S, shape (nv, f): ``S F_a`` is the actuators' generalized force.
        task_frame_ids: Pinocchio frame of each task coordinate; ``task_axes_K`` shape (f, 3) (the
            axis of a position or rotation coordinate, zero for an Euler angle: the task rows of
            every kind come from :class:`.task.TaskFunctions`).
        reference_frame_id: Pinocchio frame whose origin is A.
        platform_joint_id: the Pinocchio joint whose child body is the platform.
        virtual_joints: one :class:`VirtualJointSpec` per F_c entry.
        limit_q_indices, limit_lower, limit_upper, limit_names: position limits checked on every
            sample (joints whose URDF gives both limits; continuous joints have none).
        q_home: the home configuration, closures refined by Newton (closed to
            :data:`HOME_CLOSED_TOL`).
        use_armature: whether ``model.armature`` holds the description's armature.
        rank: rank of the closure Jacobian at ``q_home`` (:data:`RANK_RTOL`); with
            :attr:`rows`, :attr:`nv` and :attr:`mobility` it is what
            :func:`closure_jacobian_rank` reports, computed once when the model is built.
    """

    description: Description
    model: pin.Model
    constraint_models: pin.StdVec_ConstraintModel
    closures: tuple[ClosureSpec, ...]
    closure_rows: int
    joint_names: tuple[str, ...]
    joint_ids: dict[str, int]
    q_names: tuple[str, ...]
    v_names: tuple[str, ...]
    v_units: tuple[str, ...]
    actuated_v: np.ndarray
    selection: np.ndarray
    task_frame_ids: tuple[int, ...]
    task_axes_K: np.ndarray
    reference_frame_id: int
    platform_joint_id: int
    virtual_joints: tuple[VirtualJointSpec, ...]
    limit_q_indices: np.ndarray
    limit_lower: np.ndarray
    limit_upper: np.ndarray
    limit_names: tuple[str, ...]
    q_home: np.ndarray
    use_armature: bool
    rank: int

    @property
    def nq(self) -> int:
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        return int(self.model.nv)

    @property
    def rows(self) -> int:
        """Closure rows m (same as :attr:`closure_rows`)."""
        return self.closure_rows

    @property
    def mobility(self) -> int:
        """Mobility of the closed chain at home, ``nv - rank`` [-] (equals :attr:`dof`: checked
        when the model is built)."""
        return self.nv - self.rank

    @property
    def redundant_rows(self) -> int:
        """Closure rows beyond the rank, ``rows - rank``: statically indeterminate loads."""
        return self.closure_rows - self.rank

    @property
    def dof(self) -> int:
        return int(self.actuated_v.shape[0])

    @property
    def lambda_labels(self) -> tuple[str, ...]:
        return tuple(label for c in self.closures for label in c.labels)

    @property
    def lambda_units(self) -> tuple[str, ...]:
        return tuple(unit for c in self.closures for unit in c.units)

    def create_data(self) -> tuple[pin.Data, pin.StdVec_ConstraintData]:
        """Fresh ``pin.Data`` and constraint datas (one set per solve; they are mutable)."""
        return self.model.createData(), constraint_datas(self.constraint_models)

    def configuration(self, positions: dict[str, float]) -> np.ndarray:
        """A Pinocchio configuration from joint name -> position [rad or m] (every moving joint)."""
        return configuration_from_positions(self.model, self.joint_ids, positions)


def _frame_id(description: Description, model: pin.Model, link: str, what: str) -> int:
    """Frame of URDF link ``link``; fails loudly (``getFrameId`` returns nframes on a miss)."""
    if not model.existFrame(link, pin.FrameType.BODY):
        raise DescriptionError(description.sidecar_path, f"{what}: link {link!r} is not a frame of the Pinocchio model")
    return int(model.getFrameId(link, pin.FrameType.BODY))


def configuration_from_positions(model: pin.Model, joint_ids: dict[str, int], positions: dict[str, float]) -> np.ndarray:
    """Pinocchio configuration from joint positions by name; continuous joints get (cos, sin)."""
    q = pin.neutral(model)
    for name, jid in joint_ids.items():
        value = float(positions[name])
        iq = model.idx_qs[jid]
        if model.nqs[jid] == 2:
            q[iq], q[iq + 1] = np.cos(value), np.sin(value)
        else:
            q[iq] = value
    return q


def _labels(model: pin.Model, joint_names: tuple[str, ...], joint_ids: dict[str, int],
            description: Description) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    q_names: list[str] = [""] * model.nq
    v_names: list[str] = [""] * model.nv
    v_units: list[str] = [""] * model.nv
    for name in joint_names:
        jid = joint_ids[name]
        iq, iv = model.idx_qs[jid], model.idx_vs[jid]
        if model.nqs[jid] == 2:
            q_names[iq], q_names[iq + 1] = f"{name}.cos", f"{name}.sin"
        else:
            q_names[iq] = name
        v_names[iv] = name
        v_units[iv] = "m" if description.joints[name].type == "prismatic" else "rad"
    return tuple(q_names), tuple(v_names), tuple(v_units)


def _build_tree(description: Description, use_armature: bool) -> tuple[pin.Model, dict[str, int], tuple[str, ...]]:
    try:
        # The text the description's reader parsed (a xacro file's compiled output): both
        # solvers read the same URDF, never a file re-read after loading.
        if description.urdf_text:
            model = pin.buildModelFromXML(description.urdf_text)
        else:
            model = pin.buildModelFromUrdf(description.urdf_path)
    except (RuntimeError, ValueError) as err:
        raise DescriptionError(description.urdf_path, f"Pinocchio cannot read this URDF: {err}") from err
    joint_names = tuple(str(model.names[j]) for j in range(1, model.njoints))
    moving = set(description.joint_order)
    if set(joint_names) != moving:
        raise DescriptionError(
            description.urdf_path,
            f"Pinocchio's moving joints {sorted(joint_names)} differ from the description's {sorted(moving)}",
        )
    for name in joint_names:
        if model.nvs[model.getJointId(name)] != 1:
            raise DescriptionError(description.urdf_path, f"joint {name!r} is not a 1-DOF joint in Pinocchio")
    joint_ids = {name: int(model.getJointId(name)) for name in joint_names}
    model.gravity = pin.Motion(np.array(description.gravity_m_s2, dtype=float), np.zeros(3))
    armature = np.zeros(model.nv)
    if use_armature:
        for name, value in description.armature.items():
            armature[model.idx_vs[joint_ids[name]]] = value
    model.armature = armature
    payload = description.loads.payload
    if payload is not None:  # a rigid body on its platform frame: added to that joint's inertia
        frame = model.frames[_frame_id(description, model, payload.frame, "payload.frame")]
        inertia = pin.Inertia(payload.mass_kg, np.array(payload.com_m), np.array(payload.inertia_com_kg_m2))
        model.appendBodyToJoint(int(frame.parentJoint), inertia, frame.placement)
    return model, joint_ids, joint_names


def _closures(description: Description, model: pin.Model) -> tuple[pin.StdVec_ConstraintModel, tuple[ClosureSpec, ...], int]:
    models = pin.StdVec_ConstraintModel()
    specs = []
    row = 0
    for closure in description.closures.values():
        frame1 = model.frames[_frame_id(description, model, closure.frame1, f"closure {closure.name!r} frame1")]
        frame2 = model.frames[_frame_id(description, model, closure.frame2, f"closure {closure.name!r} frame2")]
        j1, j2 = int(frame1.parentJoint), int(frame2.parentJoint)
        if closure.type == "point":
            cm = pin.PointAnchorConstraintModel(model, j1, frame1.placement, j2, frame2.placement)
            comps, units = ("fx", "fy", "fz"), ("N",) * 3
        else:
            cm = pin.FrameAnchorConstraintModel(model, j1, frame1.placement, j2, frame2.placement)
            comps, units = ("fx", "fy", "fz", "mx", "my", "mz"), ("N",) * 3 + ("N m",) * 3
        models.append(cm)
        rows = slice(row, row + len(comps))
        row += len(comps)
        specs.append(ClosureSpec(name=closure.name, type=closure.type, joint1_id=j1, joint2_id=j2, rows=rows,
                                 labels=tuple(f"{closure.name}.{c}" for c in comps), units=units))
    return models, tuple(specs), row


def closure_errors(model: pin.Model, data: pin.Data, cms: list, cds: list) -> np.ndarray:
    """Stacked ``constraint_position_error`` [m, rad]; needs ``data.oMi`` current."""
    for cm, cd in zip(cms, cds):
        cm.calc(model, data, cd)
    return np.concatenate([cd.constraint_position_error for cd in cds]) if cds else np.zeros(0)


def extracted(vector: pin.StdVec_ConstraintModel | pin.StdVec_ConstraintData) -> list:
    """References to the concrete constraint models/datas held by a ``StdVec`` (they alias its
    elements: keep the vector alive and never append to it afterwards)."""
    return [vector[index].extract() for index in range(len(vector))]


def constraint_datas(cmodels: pin.StdVec_ConstraintModel) -> pin.StdVec_ConstraintData:
    """One fresh constraint data per constraint model."""
    cdatas = pin.StdVec_ConstraintData()
    for index in range(len(cmodels)):
        cdatas.append(cmodels[index].createData())
    return cdatas


def close_closures(model: pin.Model, cmodels: pin.StdVec_ConstraintModel, q: np.ndarray) -> np.ndarray:
    """Refine ``q`` so the closures close: Newton with minimum-norm steps (closures only).

    Returns the last iterate whether or not it converged; :func:`close_home` checks it.
    """
    data = model.createData()
    cdatas = constraint_datas(cmodels)
    cms, cds = extracted(cmodels), extracted(cdatas)
    q = q.copy()
    for _ in range(HOME_NEWTON_MAX_ITERATIONS):
        pin.computeJointJacobians(model, data, q)
        error = closure_errors(model, data, cms, cds)
        if error.size == 0 or np.max(np.abs(error)) < HOME_NEWTON_TOL:
            break
        J = pin.getConstraintsJacobian(model, data, cmodels, cdatas)
        step = np.linalg.lstsq(J, error, rcond=None)[0]
        q = pin.integrate(model, q, -step)
    return q


def closure_gaps(model: pin.Model, cmodels: pin.StdVec_ConstraintModel, q: np.ndarray) -> np.ndarray:
    """Max |closure row| of each closure at ``q``, shape (closures,) [m; m or rad for welds]."""
    data = model.createData()
    cdatas = constraint_datas(cmodels)
    pin.forwardKinematics(model, data, q)
    closure_errors(model, data, extracted(cmodels), extracted(cdatas))
    return np.array([float(np.max(np.abs(cdatas[index].extract().constraint_position_error)))
                     for index in range(len(cdatas))])


def close_home(description: Description, model: pin.Model, cmodels: pin.StdVec_ConstraintModel,
               closures: tuple[ClosureSpec, ...], q: np.ndarray) -> np.ndarray:
    """:func:`close_closures` from ``q``, checked: every closure row below :data:`HOME_CLOSED_TOL`.

    Raises :class:`~pkm_dyn.errors.DescriptionError` (the sidecar) naming the worst closure and
    its remaining gap when Newton cannot close the loops from the description's home.
    """
    q = close_closures(model, cmodels, q)
    gaps = closure_gaps(model, cmodels, q)
    if gaps.size and not float(np.max(gaps)) < HOME_CLOSED_TOL:
        worst = int(np.argmax(gaps))
        spec = closures[worst]
        closure = description.closures[spec.name]
        unit = "m" if spec.type == "point" else "m or rad"
        raise DescriptionError(
            description.sidecar_path,
            f"the closures cannot be closed at home: closure {spec.name!r} ({spec.type}, {closure.frame1} to "
            f"{closure.frame2}) stays open by {gaps[worst]:.3e} {unit} (max |row|) after Newton refinement; the home "
            f"must close to {HOME_CLOSED_TOL:.0e} {unit} before rank and mobility are computed (the loader accepts gaps up to "
            f"{HOME_CLOSURE_TOL:.0e} m). The loop geometry cannot absorb this gap, e.g. a pivot moved along a direction its closure "
            "cannot move: fix the geometry or the home (pkm-dyn assemble)",
        )
    return q


def _closure_jacobian(model: pin.Model, cmodels: pin.StdVec_ConstraintModel, q: np.ndarray) -> np.ndarray:
    data = model.createData()
    cdatas = constraint_datas(cmodels)
    pin.computeJointJacobians(model, data, q)
    closure_errors(model, data, extracted(cmodels), extracted(cdatas))
    return pin.getConstraintsJacobian(model, data, cmodels, cdatas)


def _rank(matrix: np.ndarray) -> int:
    if matrix.size == 0:
        return 0
    s = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(s > RANK_RTOL * s[0])) if s[0] > 0.0 else 0


def closure_jacobian_rank(description: Description) -> tuple[int, int, int]:
    """(rank, rows, nv) of the closure Jacobian at the home configuration (closures refined).

    The mobility of the closed chain is ``nv - rank``; ``rows - rank`` closure rows are
    redundant (statically indeterminate constraint loads). Unlike :func:`build_closed_loop_model`
    it does not require the mobility to match the actuators (``pkm-dyn describe`` reports it);
    it raises :class:`~pkm_dyn.errors.DescriptionError` when the home cannot be closed.
    """
    model, joint_ids, _ = _build_tree(description, use_armature=False)
    cmodels, closures, rows = _closures(description, model)
    q = close_home(description, model, cmodels, closures, configuration_from_positions(model, joint_ids, description.home))
    return _rank(_closure_jacobian(model, cmodels, q)), rows, int(model.nv)


def build_closed_loop_model(description: Description, *, use_armature: bool = True) -> ClosedLoopModel:
    """Build the Pinocchio closed-loop model of ``description``.

    Raises :class:`~pkm_dyn.errors.DescriptionError` when a named frame is missing, when the
    home cannot be closed (:func:`close_home`), or when the mobility ``nv - rank(J)`` at home
    differs from the number of actuated joints f (the solve needs the actuators to determine the
    motion). The rank, rows, nv and mobility are kept on the model (:attr:`ClosedLoopModel.rank`
    ...), so a caller that builds the model needs no separate :func:`closure_jacobian_rank`.
    """
    model, joint_ids, joint_names = _build_tree(description, use_armature)
    cmodels, closures, rows = _closures(description, model)
    q_home = close_home(description, model, cmodels, closures,
                        configuration_from_positions(model, joint_ids, description.home))
    rank = _rank(_closure_jacobian(model, cmodels, q_home))
    mobility = model.nv - rank
    if mobility != description.dof:
        raise DescriptionError(
            description.sidecar_path,
            f"the mechanism has mobility {mobility} at home (nv - rank(J): closure Jacobian rank {rank} of {rows} "
            f"rows, {model.nv} tree velocities) but {description.dof} actuated joints; the solve needs as many "
            "actuators as degrees of freedom",
        )
    q_names, v_names, v_units = _labels(model, joint_names, joint_ids, description)
    actuated_v = np.array([model.idx_vs[joint_ids[name]] for name in description.actuated_joints], dtype=int)
    selection = np.zeros((model.nv, actuated_v.shape[0]))
    selection[actuated_v, np.arange(actuated_v.shape[0])] = 1.0

    task_ids = tuple(_frame_id(description, model, t.frame, f"task coordinate {t.name!r}") for t in description.task_coordinates)
    task_axes = np.array([t.axis_K for t in description.task_coordinates], dtype=float).reshape(-1, 3)
    reference_id = _frame_id(description, model, description.reference_frame, "platform.reference_frame")
    platform_frame = model.frames[_frame_id(description, model, description.platform_link, "platform.link")]
    platform_joint = int(platform_frame.parentJoint)

    closure_index = {c.name: k for k, c in enumerate(closures)}
    virtual = []
    for limb in description.limbs:
        for vj in limb.virtual_joints:
            source: WrenchSource = "tree" if limb.closure is None else "closure"
            virtual.append(VirtualJointSpec(
                name=vj.name, type=vj.type,
                frame_id=_frame_id(description, model, vj.link, f"virtual joint {vj.name!r} link"),
                axis=np.array(vj.axis, dtype=float), point_m=np.array(vj.point_m, dtype=float), source=source,
                closure_index=None if limb.closure is None else closure_index[limb.closure]))

    limit_idx, lower, upper, limit_names = [], [], [], []
    for name in joint_names:
        joint = description.joints[name]
        if joint.type in ("revolute", "prismatic") and joint.lower is not None and joint.upper is not None:
            limit_idx.append(model.idx_qs[joint_ids[name]])
            lower.append(joint.lower)
            upper.append(joint.upper)
            limit_names.append(name)
    return ClosedLoopModel(
        description=description, model=model, constraint_models=cmodels, closures=closures, closure_rows=rows,
        joint_names=joint_names, joint_ids=joint_ids, q_names=q_names, v_names=v_names, v_units=v_units,
        actuated_v=actuated_v, selection=selection, task_frame_ids=task_ids, task_axes_K=task_axes,
        reference_frame_id=reference_id, platform_joint_id=platform_joint, virtual_joints=tuple(virtual),
        limit_q_indices=np.array(limit_idx, dtype=int), limit_lower=np.array(lower, dtype=float),
        limit_upper=np.array(upper, dtype=float), limit_names=tuple(limit_names), q_home=q_home,
        use_armature=use_armature, rank=rank,
    )


__all__ = [
    "RANK_RTOL", "ClosureSpec", "VirtualJointSpec", "ClosedLoopModel", "build_closed_loop_model",
    "closure_jacobian_rank", "close_closures", "close_home", "closure_gaps", "closure_errors", "HOME_CLOSED_TOL",
    "configuration_from_positions", "extracted",
]
