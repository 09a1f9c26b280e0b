"""The motion checks of ``scenekit validate``: every joint driven, then gravity alone.

Two runs per simulator, each ``seconds`` long, with the stage's own drives
(the gains :mod:`assetio.physics` authored):

- **drive**: every limited joint is driven to ``TARGET_FRACTION`` of its range
  (``lower + 0.6 (upper - lower)``) and must end within ``DRIVE_TOLERANCE``
  of it; continuous joints keep their rest target;
- **gravity**: every drive off (no stiffness, no damping; joint friction and
  armature stay), every movable joint of a fixed-base object must end within
  ``REST_TOLERANCE`` of its rest state (a free object falls or settles, and
  the landing may jolt its parts: its joints are not held to it).

Newton runs the USD stage; MuJoCo each object's MJCF (joints by their
``scenekit:name``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "DRIVE_TOLERANCE",
    "REST_TOLERANCE",
    "TARGET_FRACTION",
    "JointCheck",
    "run_mujoco",
    "run_newton",
    "target",
]

TARGET_FRACTION = 0.6
"""Where in its range each limited joint is driven to."""

DRIVE_TOLERANCE = (math.radians(2.0), 0.005)
"""How close a driven joint must end to its target: (rad, m)."""

REST_TOLERANCE = (math.radians(1.0), 0.002)
"""How far a joint may move under gravity with drives off: (rad, m)."""


@dataclass
class JointCheck:
    """One movable joint of an object, and where each simulator left it.

    Attributes:
        path: the joint's prim path in the stage.
        name: the joint's own name (``scenekit:name``; its MJCF name).
        angular: rad (revolute) or m (prismatic).
        target: the drive run's target, None for a joint without limits.
        reached: simulator -> position at the end of the drive run.
        moved: simulator -> |position - rest| at the end of the gravity run.
        held: the gravity run's tolerance applies (the object is fixed-base).
    """

    path: str
    name: str
    angular: bool
    target: float | None
    reached: dict[str, float] = field(default_factory=dict)
    moved: dict[str, float] = field(default_factory=dict)
    held: bool = True

    def failures(self, sim: str) -> list[str]:
        """What ``sim``'s runs found wrong with this joint, one line each."""
        if sim not in self.moved:
            return [f"{sim}: {self.name}: not in the simulated model"]
        out = []
        unit, scale = ("deg", math.degrees(1.0)) if self.angular else ("mm", 1e3)
        k = 0 if self.angular else 1
        if self.target is not None and sim in self.reached:
            off = abs(self.reached[sim] - self.target)
            if not off <= DRIVE_TOLERANCE[k]:
                out.append(
                    f"{sim}: {self.name}: driven to {self.target * scale:.1f} {unit}, reached "
                    f"{self.reached[sim] * scale:.1f} (off {off * scale:.1f}, at most "
                    f"{DRIVE_TOLERANCE[k] * scale:g})"
                )
        if self.held and not self.moved[sim] <= REST_TOLERANCE[k]:
            out.append(
                f"{sim}: {self.name}: moved {self.moved[sim] * scale:.1f} {unit} under gravity "
                f"with drives off (at most {REST_TOLERANCE[k] * scale:g})"
            )
        return out


def target(lower: float | None, upper: float | None) -> float | None:
    """The drive run's target for a joint of limits ``(lower, upper)``, None without."""
    if lower is None or upper is None:
        return None
    return lower + TARGET_FRACTION * (upper - lower)


def run_newton(stage: str | Path, joints: Iterable[JointCheck], seconds: float):
    """Both runs of the USD ``stage`` in Newton, filling each joint's ``reached``
    and ``moved``; returns the two :class:`~assetio.sim.DriveResult` (drive,
    gravity) for the caller's body checks. Raises what Newton raises."""
    from assetio.sim import drive_newton

    return _run("newton", drive_newton, stage, joints, seconds, key=lambda j: j.path)


def run_mujoco(mjcf: str | Path, joints: Iterable[JointCheck], seconds: float):
    """Both runs of one object's MJCF in MuJoCo, as :func:`run_newton`."""
    from assetio.sim import drive_mujoco

    return _run("mujoco", drive_mujoco, mjcf, joints, seconds, key=lambda j: j.name)


def _run(sim: str, drive, model, joints: Iterable[JointCheck], seconds: float, key):
    """The drive run and the gravity run of ``model`` with ``drive`` (a function of
    :mod:`assetio.sim`), each joint known to it by ``key(joint)``."""
    joints = list(joints)
    targets = {key(j): j.target for j in joints if j.target is not None}
    driven = drive(model, targets, seconds=seconds)
    still = drive(model, {}, seconds=seconds, drives=False)
    for j in joints:
        if key(j) in driven.q:
            j.reached[sim] = driven.q[key(j)]
        if key(j) in still.q:
            j.moved[sim] = abs(still.q[key(j)])
    return driven, still
