"""``scenekit validate``: does a built stage load and move in a simulator?

Per object under ``/World/Objects``, three checks:

1. ``usd``: UsdValidation's registered validators report no error on its prims;
2. ``physics``: the UsdPhysics parser finds its articulation (for objects
   with joints) and every one of its joints connects two of its bodies;
3. ``newton``: the stage loads in Newton and is simulated for ``seconds``
   with each articulated object's movable joint of the largest travel (the
   first by path among equals) driven toward a target inside its limits
   (gains critically damped from the moving part's mass): poses stay
   finite, the driven joint gets at least halfway to its target, and every
   body welded to the world (fixed-base roots) stays within 1 cm.

The verdict per object is ``pass`` only when all three pass.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ObjectVerdict", "validate_stage"]

_ROOT = "/World/Objects"

_LEVER_M = 0.3
"""Distance of a hinged part's mass from its axis, for drive gains and travel (m)."""


@dataclass
class ObjectVerdict:
    """What validation found for one object."""

    id: str
    checks: dict[str, bool] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    driven: dict[str, float] | None = None  # joint path, target, reached

    @property
    def ok(self) -> bool:
        return bool(self.checks) and all(self.checks.values())


def _usd_errors(stage) -> list:
    from pxr import UsdValidation

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    return [
        e
        for e in UsdValidation.ValidationContext(validators).Validate(stage)
        if e.GetType() == UsdValidation.ValidationErrorType.Error
    ]


def _error_paths(error) -> list[str]:
    return [str(site.GetPrim().GetPath()) for site in error.GetSites() if site.GetPrim()]


def _drive_target(lower: float | None, upper: float | None, angular: bool) -> float:
    if lower is None or upper is None:  # continuous
        return 0.6
    span_end = upper if abs(upper) >= abs(lower) else lower
    return 0.5 * span_end if angular else 0.6 * span_end


def validate_stage(path: str | os.PathLike, seconds: float = 1.0) -> list[ObjectVerdict]:
    """Check every object of the stage at ``path`` (see the module doc)."""
    from pxr import Tf, Usd, UsdPhysics

    path = Path(path)
    if path.is_dir():  # a build folder: its stage
        if not (path / "scene.usda").is_file():
            raise FileNotFoundError(f"{path}: a folder without scene.usda (not a scenekit build)")
        path = path / "scene.usda"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as e:
        first = str(e).strip().splitlines()[-1].strip()
        raise ValueError(f"{path}: cannot open as a USD stage ({first})") from None
    if stage is None:
        raise FileNotFoundError(f"{path}: cannot open as a USD stage")
    root = stage.GetPrimAtPath(_ROOT)
    if not root:
        raise ValueError(f"{path}: no {_ROOT} (not a scenekit stage)")
    verdicts = {p.GetName(): ObjectVerdict(id=p.GetName()) for p in root.GetChildren()}

    errors = _usd_errors(stage)
    for v in verdicts.values():
        mine = [e for e in errors if any(p.startswith(f"{_ROOT}/{v.id}") for p in _error_paths(e))]
        v.checks["usd"] = not mine
        v.notes += [e.GetMessage() for e in mine[:3]]

    parsed = UsdPhysics.UsdPhysicsLoadStageFromPrimRange(stage, ["/World"])
    articulations = {str(p) for p in parsed.get(UsdPhysics.ObjectType.Articulation, ([], []))[0]}
    bodies = {str(p) for p in parsed.get(UsdPhysics.ObjectType.RigidBody, ([], []))[0]}
    joints: dict[str, object] = {}
    for kind in (
        UsdPhysics.ObjectType.RevoluteJoint,
        UsdPhysics.ObjectType.PrismaticJoint,
        UsdPhysics.ObjectType.FixedJoint,
    ):
        for p, desc in zip(*parsed.get(kind, ([], [])), strict=True):
            joints[str(p)] = (kind, desc)
    drives: dict[str, tuple[str, float, bool, float]] = {}
    anchored: dict[str, list[str]] = {}  # object id -> bodies welded to the world
    for v in verdicts.values():
        prefix = f"{_ROOT}/{v.id}/"
        mine = {p: d for p, d in joints.items() if p.startswith(prefix)}
        movable = {p: d for p, d in mine.items() if d[0] != UsdPhysics.ObjectType.FixedJoint}
        ok = any(b.startswith(prefix) for b in bodies)
        if movable and f"{_ROOT}/{v.id}" not in articulations:
            ok = False
            v.notes.append("joints but no articulation root")
        for p, (_, desc) in mine.items():
            ends = [str(desc.body0), str(desc.body1)]
            if str(desc.body1) not in bodies or (ends[0] and ends[0] not in bodies | {""}):
                ok = False
                v.notes.append(f"{p}: body0/body1 {ends} are not rigid bodies")
        v.checks["physics"] = ok
        anchored[v.id] = [
            str(d.body1)
            for d in (d for k, d in mine.values() if k == UsdPhysics.ObjectType.FixedJoint)
            if not str(d.body0)
        ]
        if movable:
            ranges = {q: _range(*d) for q, d in movable.items()}
            # the joint that moves its part furthest (a door before its knob):
            # a travel of millimetres is within the solver's slop
            p = max(sorted(movable), key=lambda q: _travel(*ranges[q]))
            angular, lo, hi = ranges[p]
            target = _drive_target(lo, hi, angular)
            drives[v.id] = (p, target, angular, _moving_mass(stage, str(movable[p][1].body1)))

    _simulate(path, verdicts, drives, anchored, seconds)
    return list(verdicts.values())


def _range(kind, desc) -> tuple[bool, float | None, float | None]:
    """(angular, lower, upper) of a parsed joint, in radians or metres; the
    bounds are None where it has no finite limits."""
    from pxr import UsdPhysics

    angular = kind == UsdPhysics.ObjectType.RevoluteJoint
    lo, hi = desc.limit.lower, desc.limit.upper
    if not (desc.limit.enabled and math.isfinite(lo) and math.isfinite(hi)):
        return angular, None, None
    return (angular, math.radians(lo), math.radians(hi)) if angular else (angular, lo, hi)


def _travel(angular: bool, lower: float | None, upper: float | None) -> float:
    """How far a joint moves its part over its range, in metres (an angle at
    _LEVER_M from the axis, as the drive gains assume; no limits: a full turn)."""
    if lower is None or upper is None:
        return _LEVER_M * 2 * math.pi if angular else math.inf
    return _LEVER_M * (upper - lower) if angular else upper - lower


def _moving_mass(stage, body: str) -> float:
    from pxr import UsdPhysics

    prim = stage.GetPrimAtPath(body) if body else None
    if not prim:
        return 1.0
    mass = UsdPhysics.MassAPI(prim).GetMassAttr().Get()
    return float(mass) if mass and mass > 0 else 1.0


def _simulate(path, verdicts, drives, anchored, seconds) -> None:
    from assetio.sim import drive_newton

    targets = {p: t for p, t, _, _ in drives.values()}
    # Critically damped at 2 Hz for the moving body's mass (taken _LEVER_M
    # from a hinge): stiff enough to move it within a second, never violent.
    omega = 2 * math.pi * 2.0
    gains = {}
    for p, _, angular, mass in drives.values():
        inertia = mass * _LEVER_M**2 if angular else mass
        ke = inertia * omega**2
        gains[p] = (ke, 2.0 * math.sqrt(ke * inertia))
    try:
        result = drive_newton(path, targets, gains, seconds=seconds)
    except Exception as e:  # Newton rejects the stage: every object fails
        for v in verdicts.values():
            v.checks["newton"] = False
            v.notes.append(f"newton: {type(e).__name__}: {e}")
        return
    for v in verdicts.values():
        prefix = f"{_ROOT}/{v.id}/"
        ok = result.finite
        if not result.finite:
            v.notes.append("newton: non-finite body poses")
        if v.id in drives:
            p, target, angular, _ = drives[v.id]
            reached = result.q.get(p, 0.0)
            v.driven = {"joint": p, "target": target, "reached": reached}
            if not abs(reached - target) <= 0.5 * abs(target):
                ok = False
                unit = "rad" if angular else "m"
                v.notes.append(f"newton: {p} reached {reached:.3f} of {target:.3f} {unit}")
        drifts = {b: d for b, d in result.body_drift.items() if b.startswith(prefix)}
        for b in anchored.get(v.id, []):
            if b in drifts and not drifts[b] <= 0.01:
                ok = False
                v.notes.append(f"newton: {b} is fixed to the world but moved {drifts[b]:.3f} m")
        v.checks["newton"] = bool(ok)
