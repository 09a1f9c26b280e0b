"""Joint physics from the parts themselves: drive gains, damping, friction, armature.

One rule for every movable joint (docs/physics.md), used alike by the USD,
MJCF and URDF writers:

- **effective inertia** ``I``: the moving subtree's moment of inertia about the
  joint's axis through its pivot, at rest (revolute, continuous), or its mass
  (prismatic), from :attr:`~assetio.model.ArticulatedObject.inertials`;
- **armature** ``ARMATURE_FRACTION * I``: rotor-like inertia that conditions a
  light part's joint without changing how it moves much;
- **friction** ``FRICTION_MARGIN *`` the largest gravity torque (force) the
  subtree exerts about (along) the axis anywhere in the joint's range, so
  that nothing drifts under gravity with its drive off;
- **drive**: critically damped at the natural frequency ``omega`` of the joint
  with its armature, ``k = (I + armature) omega^2``, ``c = 2 (I + armature) omega``;
  ``omega`` is ``2 pi FREQUENCY_HZ``, raised where friction would otherwise
  hold the joint more than ``DEADBAND`` from its target (``friction / k``), and
  at most ``2 pi MAX_FREQUENCY_HZ``. A critically damped joint covers 95 % of
  a step in ``4.74 / omega`` (0.38 s at 2 Hz).

In MuJoCo (and Newton's MuJoCo solver) joint friction is a soft constraint
that lets a loaded joint creep; ``MUJOCO_FRICTION_SOLIMP`` makes it near hard
(the laptop lid of the kitchen example creeps 0.02 deg in 2 s instead of 2.6).

Units: SI, per radian for angular joints (the USD writer converts to degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .kinematics import forward_kinematics
from .model import ArticulatedObject, Joint, JointType

__all__ = [
    "ARMATURE_FRACTION",
    "DEADBAND",
    "FREQUENCY_HZ",
    "FRICTION_MARGIN",
    "GRAVITY",
    "MAX_FREQUENCY_HZ",
    "MUJOCO_FRICTION_SOLIMP",
    "JointDynamics",
    "joint_dynamics",
]

FREQUENCY_HZ = 2.0
"""Natural frequency of every drive (Hz), unless friction asks for more."""

MAX_FREQUENCY_HZ = 20.0
"""Ceiling of a drive's natural frequency (Hz): 0.25 rad per 2 ms step."""

DEADBAND = (math.radians(0.5), 0.001)
"""Largest steady error joint friction may leave against a drive: (rad, m)."""

FRICTION_MARGIN = 1.5
"""Joint friction over the largest gravity torque (force) it must hold."""

ARMATURE_FRACTION = 0.1
"""Armature over the joint's effective inertia."""

GRAVITY = 9.81
"""m/s^2."""

MUJOCO_FRICTION_SOLIMP = (0.999, 0.9999, 0.001, 0.5, 2.0)
"""MuJoCo ``solimpfriction`` of every joint (d0, dmax, width, midpoint, power):
impedance near 1, so friction holds a joint instead of letting it creep
(MuJoCo's default is 0.9 0.95 0.001 0.5 2)."""

_RANGE_SAMPLES = 181

_MIN_INERTIA = 1e-9
"""kg m^2 or kg: floor of an effective inertia (a part of no extent on its axis)."""


@dataclass(frozen=True)
class JointDynamics:
    """One movable joint's physics, SI (per radian for angular joints).

    Attributes:
        inertia: effective inertia about the axis (kg m^2) or moving mass (kg).
        armature: added joint inertia, same unit as ``inertia``.
        gravity_load: largest gravity torque (N m) or force (N) over the range.
        friction: Coulomb joint friction, N m or N.
        stiffness: drive stiffness, N m/rad or N/m.
        damping: drive (and passive) damping, N m s/rad or N s/m.
    """

    inertia: float
    armature: float
    gravity_load: float
    friction: float
    stiffness: float
    damping: float

    @property
    def frequency(self) -> float:
        """The drive's natural frequency, Hz."""
        return math.sqrt(self.stiffness / (self.inertia + self.armature)) / (2 * math.pi)


def joint_dynamics(
    obj: ArticulatedObject, gravity: np.ndarray | None = None
) -> dict[str, JointDynamics]:
    """Joint name -> :class:`JointDynamics` for every movable joint of ``obj``.

    ``gravity``: (3,) m/s^2 in the object frame (default ``GRAVITY`` along -Z,
    the object upright); the USD and MJCF writers pass their placement's.
    """
    g = np.array([0.0, 0.0, -GRAVITY]) if gravity is None else np.asarray(gravity, dtype=float)
    poses = forward_kinematics(obj)
    out = {}
    for joint in obj.movable_joints:
        frame = poses[joint.parent] @ joint.origin
        pivot, axis = frame[:3, 3], frame[:3, :3] @ joint.axis
        links = obj.subtree(joint.child)
        mass, com, moment = _subtree(obj, poses, links, pivot, axis)
        angular = joint.type.angular
        inertia = max(moment if angular else mass, _MIN_INERTIA)
        load = _gravity_load(joint, axis, com - pivot, mass * g)
        armature = ARMATURE_FRACTION * inertia
        total = inertia + armature
        friction = FRICTION_MARGIN * load
        omega = 2 * math.pi * FREQUENCY_HZ
        omega = max(omega, math.sqrt(friction / (total * DEADBAND[0 if angular else 1])))
        omega = min(omega, 2 * math.pi * MAX_FREQUENCY_HZ)
        out[joint.name] = JointDynamics(
            inertia=inertia,
            armature=armature,
            gravity_load=load,
            friction=friction,
            stiffness=total * omega**2,
            damping=2.0 * total * omega,
        )
    return out


def _subtree(obj, poses, links, pivot, axis) -> tuple[float, np.ndarray, float]:
    """(mass, centre of mass, moment about the line ``pivot`` + t ``axis``) of ``links``."""
    mass, moment, inertia = 0.0, np.zeros(3), 0.0
    for name in links:
        props = obj.inertials[name]
        R, t = poses[name][:3, :3], poses[name][:3, 3]
        c = R @ props.com + t
        a, r = R.T @ axis, c - pivot
        mass += props.mass
        moment += props.mass * c
        inertia += float(a @ props.inertia @ a) + props.mass * float(r @ r - (r @ axis) ** 2)
    return mass, moment / mass, inertia


def _gravity_load(joint: Joint, axis, r: np.ndarray, weight: np.ndarray) -> float:
    """Largest |gravity torque| about ``axis`` (revolute: the centre of mass at
    ``r`` from the pivot turned through the range) or |force| along it (prismatic)."""
    if joint.type is JointType.PRISMATIC:
        return abs(float(weight @ axis))
    lo, hi = joint.limits if joint.limits is not None else (-math.pi, math.pi)
    q = np.linspace(lo, hi, _RANGE_SAMPLES)
    radial = r - (r @ axis) * axis  # turns with q: cos q radial + sin q (axis x radial)
    tangent = np.cross(axis, radial)
    torque = np.cos(q) * (axis @ np.cross(radial, weight)) + np.sin(q) * (
        axis @ np.cross(tangent, weight)
    )
    return float(np.abs(torque).max())
