r"""Home-level diagnosis of a closed-loop model, with Pinocchio's own kinematics.

Before a trajectory is solved, the matrices every sample needs are checked at the home
configuration ``clm.q_home`` (closures closed), so that a description whose joints or task
coordinates are dependent is reported as such, not later as a Newton failure along the path:

* each limb's six joint twists (its tree joints' columns of ``data.J``, the three revolutes of a
  cut S joint about the closure point, its virtual joints) must be independent: dependent virtual
  joints make its constraint wrenches, hence F_c, undefined;
* ``K = [J; J_t]`` (closure + task Jacobian, :mod:`.kinematics`) must have full column rank: the
  task coordinates must fix the mechanism;
* ``[S J^T]`` (:mod:`.dynamics`) must have full row rank: the actuators must determine the
  motion.

Each is a 2-norm condition number (SI units) against the solver's own bound
:data:`~pkm_dyn.pinocchio_model.kinematics.CONDITION_NUMBER_BOUND`; a failure is a
:class:`~pkm_dyn.errors.DescriptionError` naming the sidecar and the joints or coordinates.
Shares nothing with the screw solver's ``check_home`` but the description.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import DescriptionError
from .kinematics import CONDITION_NUMBER_BOUND
from .model import ClosedLoopModel, closure_errors, constraint_datas, extracted
from .task import TaskFunctions


def _condition(matrix: np.ndarray, rank_needed: int) -> float:
    """s_max / s_(rank_needed), inf when that singular value is zero or missing."""
    s = np.linalg.svd(matrix, compute_uv=False)
    if s.size < rank_needed or rank_needed == 0:
        return float("inf") if rank_needed else 1.0
    return float(s[0] / s[rank_needed - 1]) if s[rank_needed - 1] > 0.0 else float("inf")


def limb_twists_world(clm: ClosedLoopModel, data: pin.Data, limb_index: int) -> tuple[np.ndarray, list[str]]:
    """The limb's six joint twists (6, 6) at the world origin, in world axes, at the
    configuration of the last ``computeJointJacobians``; and their joint names."""
    desc = clm.description
    model = clm.model
    limb = desc.limbs[limb_index]
    columns, names = [], []
    for name in limb.tree_joints:
        columns.append(data.J[:, model.idx_vs[clm.joint_ids[name]]].copy())
        names.append(name)
    if limb.cut_joint_count:
        closure = desc.closures[limb.closure]
        fid = model.getFrameId(closure.frame2, pin.FrameType.BODY)
        point = pin.updateFramePlacement(model, data, fid).translation
        for k, axis in enumerate(np.eye(3)):
            columns.append(np.concatenate([np.cross(point, axis), axis]))
            names.append(f"{closure.name}_S{'xyz'[k]}")
    for vj in limb.virtual_joints:
        placement = pin.updateFramePlacement(model, data, model.getFrameId(vj.link, pin.FrameType.BODY))
        s = placement.rotation @ np.asarray(vj.axis, dtype=float)
        r = placement.rotation @ np.asarray(vj.point_m, dtype=float) + placement.translation
        columns.append(np.concatenate([np.cross(r, s), s]) if vj.type == "revolute" else np.concatenate([s, np.zeros(3)]))
        names.append(vj.name)
    return np.array(columns).T.reshape(6, -1), names


def check_home(clm: ClosedLoopModel, bound: float = CONDITION_NUMBER_BOUND) -> dict[str, float]:
    """Raise :class:`~pkm_dyn.errors.DescriptionError` when a limb's joints, the task
    coordinates or the actuators are dependent at ``clm.q_home``; return the condition numbers
    (``"limb <name>"``, ``"K"``, ``"[S J^T]"``) otherwise."""
    desc, model = clm.description, clm.model
    data = model.createData()
    cdatas = constraint_datas(clm.constraint_models)
    q = clm.q_home
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    closure_errors(model, data, extracted(clm.constraint_models), extracted(cdatas))
    conditions: dict[str, float] = {}
    where = "at the home configuration (Pinocchio model)"

    for li, limb in enumerate(desc.limbs):
        twists, names = limb_twists_world(clm, data, li)
        cond = _condition(twists, 6)
        conditions[f"limb {limb.name}"] = cond
        if not cond <= bound:
            virtual = [vj.name for vj in limb.virtual_joints]
            raise DescriptionError(
                desc.sidecar_path,
                f"the joints of limb {limb.name!r} are dependent {where}: its six joint twists {names} have condition "
                f"number {cond:.3e} > {bound:.0e}; a virtual joint ({virtual}) repeats a motion the limb's other joints "
                "allow: choose virtual joints that complete the limb to six independent joints",
            )

    m = clm.closure_rows
    J = pin.getConstraintsJacobian(model, data, clm.constraint_models, cdatas) if m else np.zeros((0, clm.nv))
    frames = clm.task_frame_ids
    # the task rows of every kind (positions and angles), as the kinematics builds them
    placements = [pin.updateFramePlacement(model, data, fid) for fid in frames]
    jacobians = [pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED) for fid in frames]
    J_t = (TaskFunctions(desc.task_coordinates).jacobian_rows(placements, jacobians) if frames
           else np.zeros((0, clm.nv)))
    cond = _condition(np.vstack([J, J_t]), clm.nv)
    conditions["K"] = cond
    if not cond <= bound:
        names = [t.name for t in desc.task_coordinates]
        raise DescriptionError(
            desc.sidecar_path,
            f"the task coordinates {names} are dependent (or measure a constrained motion) {where}: the closure + task "
            f"Jacobian K = [J; J_t] has condition number {cond:.3e} > {bound:.0e}, so they do not fix the mechanism; "
            "choose independent task coordinates",
        )

    D = np.hstack([clm.selection, J.T])
    cond = _condition(D, clm.nv)
    conditions["[S J^T]"] = cond
    if not cond <= bound:
        raise DescriptionError(
            desc.sidecar_path,
            f"the actuated joints {list(desc.actuated_joints)} do not determine the motion {where}: [S J^T] has "
            f"condition number {cond:.3e} > {bound:.0e} (dependent actuators, or a singular home)",
        )
    return conditions


__all__ = ["check_home", "limb_twists_world"]
