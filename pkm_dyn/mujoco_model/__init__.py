"""The MuJoCo model: a third engine with its own URDF parser and its own rigid-body dynamics.

The only modules of pkm-dyn that import ``mujoco`` (the optional extra ``pkm-dyn[mujoco]``).
:mod:`.model` compiles a description with MuJoCo's URDF parser (compiler settings injected in
memory) and adds the closures as ``MjSpec`` equality constraints between sites, and the
actuators; :mod:`.kinematics` solves the closed-loop kinematics with MuJoCo's own kinematics;
:mod:`.dynamics` solves ``[S J^T] [F_a; lambda] = M a + c`` with MuJoCo's mass matrix and bias
forces and derives F_c from the wrench each limb applies on the platform; :mod:`.solver` runs a
trajectory and reports MuJoCo's native soft-constraint answer beside the exact one.
"""
from .model import (
    COMPILER_ATTRIBUTES, INERTIA_FLOOR_KG_M2, MASS_FLOOR_KG, SOLIMP, SOLREF, MujocoModel, build_mujoco_model,
    inertia_mismatches, urdf_for_mujoco,
)
from .solver import MujocoResult, SoftAnswer, solve, solve_model

__all__ = [
    "COMPILER_ATTRIBUTES", "INERTIA_FLOOR_KG_M2", "MASS_FLOOR_KG", "SOLIMP", "SOLREF", "MujocoModel",
    "build_mujoco_model", "inertia_mismatches", "urdf_for_mujoco", "MujocoResult", "SoftAnswer", "solve", "solve_model",
]
