r"""Which constraint intensities F_c depend on the modelling choice of ``body_owners``.

Eq. (10) counts every body once, with the partial screws of the limb that owns it. A body on
several limbs' chains (the shared-frame TriMule's rotary frame, on limbs 2, 3 and 4) can be
given to any of them: the F_a columns of its partial screws ``T = Ad J_a G W^-T A`` (Eq. 5) are
the same through every chain, since a real motion (``qdot_c = 0``) moves the body one way
whatever chain computes it, but an F_c column is the body's twist under a *virtual* motion of
the locked joint k, and that motion is realised differently through different chains when the
closures are redundant. Where the column differs between two owners, the body's inertial and
gravity wrench (any mass, any motion) enters F_c,k differently: F_c,k is not determined by the
physics but by the choice of owner, i.e. statically indeterminate.

The criterion is analytic and purely kinematic (no mass enters, so it also covers massless
shared bodies and does not depend on the trajectory's loads): at a few configurations of the
trajectory, every shared moving body's partial screws are formed with each limb that carries it
(the solver's own :func:`~pkm_dyn.screw.kinematics.partial_screws`), and F_c channel k is
indeterminate when its column changes by more than :data:`OWNER_CHOICE_TOL`.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .chains import Body, ScrewModel
from .kinematics import Configuration, partial_screws

#: A partial screw entry is a body twist per unit joint rate, of the size of the mechanism's
#: lever arms (0.1-1 m for the shipped descriptions) or 1 (rotations). Built from ``J_i^-1`` and
#: ``W^-1`` with condition numbers below ~30 along the shipped trajectories, its round-off is
#: ~1e-14 of the largest entry; a genuine owner dependence is of the size of a lever arm. 1e-9 of
#: the largest entry (floored at 1) sits between them with five decades each way.
OWNER_CHOICE_TOL = 1e-9
#: Configurations of the trajectory at which the criterion is evaluated (evenly spaced): a
#: column that differs somewhere differs at a generic pose, and a few guard against an isolated
#: pose where two columns happen to coincide.
CHECK_SAMPLES = 5


@dataclass(frozen=True)
class SharedBody:
    """A moving body on several limbs' chains.

    Attributes:
        link: the body's link (the child of its moving joint).
        carriers: indices of the limbs whose tree path holds it.
        owner: the limb the description gives it to (``body_owners``), None for a massless body.
    """

    link: str
    carriers: tuple[int, ...]
    owner: int | None


@dataclass(frozen=True)
class Indeterminacy:
    """The screw side's own statement of indeterminacy.

    Attributes:
        constraints: names of the F_c channels (virtual joints) that depend on the owner choice.
        shared_bodies: the bodies on several chains (empty: every body has one possible owner,
            F_c is determinate by this criterion).
        column_change: per F_c channel, the largest relative change of its partial screw column
            between owners (N, 6 - f) -> (6 - f,) [-].
        note: one sentence for the report.
    """

    constraints: tuple[str, ...]
    shared_bodies: tuple[SharedBody, ...]
    column_change: np.ndarray
    note: str


def shared_bodies(model: ScrewModel) -> tuple[SharedBody, ...]:
    """Moving bodies (not the base, not the platform) on more than one limb's tree path."""
    desc = model.description
    platform_body = desc.body_of(desc.platform_link)
    found = []
    for name in desc.joint_order:
        link = desc.joints[name].child
        if desc.body_of(link) == platform_body:
            continue
        carriers = tuple(li for li, limb in enumerate(desc.limbs) if name in limb.tree_joints)
        if len(carriers) < 2:
            continue
        owner = next((li for li, limb in enumerate(desc.limbs)
                      if any(desc.body_of(b) == link for b in limb.bodies)), None)
        found.append(SharedBody(link=link, carriers=carriers, owner=owner))
    return tuple(found)


def _probe_body(model: ScrewModel, link: str, limb: int) -> Body:
    """A unit body on ``link`` owned by ``limb`` (only its kinematics matter here)."""
    desc = model.description
    joint = desc.parent_joint_of(link)
    assert joint is not None
    return Body(link=link, link_index=model.link_index(link), owner=limb,
                joint_count=desc.limbs[limb].tree_joints.index(joint.name) + 1, mass_kg=1.0, com_m=np.zeros(3),
                inertia_com_kg_m2=np.eye(3), s_joint_body=False, active_limb=model.limbs[limb].active)


def owner_indeterminacy(model: ScrewModel, config: Configuration) -> Indeterminacy:
    """Apply the criterion (module docstring) at the configurations in ``config`` (N samples;
    pass a handful, e.g. :data:`CHECK_SAMPLES` of the trajectory)."""
    f = model.dof
    names = tuple(vj.name for _, vj in model.description.virtual_joints)
    change = np.zeros(len(names))
    bodies = shared_bodies(model)
    for shared in bodies:
        reference_limb = shared.owner if shared.owner is not None else shared.carriers[0]
        T_ref = partial_screws(model, config, _probe_body(model, shared.link, reference_limb))
        scale = max(1.0, float(np.max(np.abs(T_ref))))
        for limb in shared.carriers:
            if limb == reference_limb:
                continue
            T = partial_screws(model, config, _probe_body(model, shared.link, limb))
            delta = np.abs(T - T_ref).max(axis=(0, 1)) / scale  # per column
            change = np.maximum(change, delta[f:])
    constraints = tuple(name for name, c in zip(names, change) if c > OWNER_CHOICE_TOL)
    if not bodies:
        note = "determinate: every body lies on one limb's chain, so Eq. (10) leaves no owner to choose"
    elif not constraints:
        note = (f"determinate: the shared bodies {[b.link for b in bodies]} enter F_c the same way through every "
                "chain that carries them")
    else:
        owners = ", ".join(f"{b.link} (on limbs {[model.limbs[c].name for c in b.carriers]})" for b in bodies)
        note = (f"statically indeterminate: F_c component(s) {', '.join(constraints)} depend on which limb owns "
                f"{owners} (body_owners); F_a and the other components do not")
    return Indeterminacy(constraints=constraints, shared_bodies=bodies, column_change=change, note=note)


def sample_configuration(config: Configuration, count: int = CHECK_SAMPLES) -> Configuration:
    """``count`` evenly spaced samples of ``config`` (all of them when it has fewer)."""
    n = config.joint_positions.shape[0]
    index = np.unique(np.linspace(0, n - 1, min(n, count)).round().astype(int))
    fields = {}
    for name in config.__dataclass_fields__:
        value = getattr(config, name)
        fields[name] = (tuple(v[index] for v in value) if isinstance(value, tuple)
                        else None if value is None else value[index])
    return replace(config, **fields)


__all__ = ["OWNER_CHOICE_TOL", "CHECK_SAMPLES", "SharedBody", "Indeterminacy", "shared_bodies",
           "owner_indeterminacy", "sample_configuration"]
