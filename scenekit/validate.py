"""``scenekit validate``: does a built stage load and move in a simulator?

Per object under ``/World/Objects``, three checks:

1. ``usd``: UsdValidation's registered validators report no error on its prims;
2. ``physics``: what the simulators reject, read from the stage before any
   simulation (:func:`object_problems`): mass, centre of mass and inertia
   finite and positive, joint axes ``X``/``Y``/``Z``, every joint's body0/body1
   naming one rigid body that exists (body0 empty: the world), a fixed-base
   object's weld to the world, meshes whose face indices name their points,
   convex pieces of at most ``MAX_HULL_VERTICES`` points; and the UsdPhysics
   parser finds its articulation (for objects with joints) and every one of
   its joints connects two of its bodies;
3. ``newton``: the objects that passed 1 and 2 are loaded in Newton with the
   stage's own drives and simulated twice for ``seconds``
   (:mod:`scenekit.motion`): every limited joint driven to 60 % of its range
   must end within 2 deg / 5 mm of it; with every drive off, every movable
   joint of an object welded to the world must stay within 1 deg / 2 mm of
   rest under gravity (a free object falls or settles); poses stay
   finite, and every body welded to the world (fixed-base roots) within 2 mm;
4. ``mujoco``: the same two runs of each such object's MJCF, where the build
   wrote one (``objects/<id>/mjcf/<id>.xml`` beside the stage; without it the
   check is left out, and a note says so).

Each joint that fails says so in its object's notes, by its own name
(``newton: joint_3: driven to 53.4 deg, reached 45.1 ...``); every joint's
figures are in :attr:`ObjectVerdict.joints`.

An object's verdict is ``pass`` only when all three pass; a check that was
not run (``newton`` for an object that failed 1 or 2, or when Newton cannot
load the stage) is ``None``. What concerns the whole stage, an empty stage or
one Newton cannot load, is one entry of :attr:`StageVerdict.problems`, not a
failure of every object.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from .motion import JointCheck, run_mujoco, run_newton, target

__all__ = ["JointCheck", "ObjectVerdict", "StageVerdict", "validate_stage"]

_ROOT = "/World/Objects"

_ANCHOR_TOLERANCE = 0.002
"""m a body welded to the world may move in either run."""

_AXES = ("X", "Y", "Z")


@dataclass
class ObjectVerdict:
    """What validation found for one object.

    ``checks``: check name -> True (passed), False (failed) or None (not run).
    ``joints``: joint prim path -> its :class:`~scenekit.motion.JointCheck`,
    for every movable joint.
    """

    id: str
    checks: dict[str, bool | None] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    joints: dict[str, JointCheck] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return bool(self.checks) and all(c is True for c in self.checks.values())

    @property
    def failed(self) -> bool:
        """Some check ran and failed (an object merely unchecked is neither ok nor failed)."""
        return any(c is False for c in self.checks.values())


@dataclass
class StageVerdict:
    """What validation found for a stage: a verdict per object, and what
    concerns the stage as a whole (no objects; Newton cannot load it), once.

    Iterating gives the object verdicts.
    """

    path: Path
    objects: list[ObjectVerdict] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return bool(self.objects) and not self.problems and all(o.ok for o in self.objects)

    def __iter__(self) -> Iterator[ObjectVerdict]:
        return iter(self.objects)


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


def validate_stage(path: str | os.PathLike, seconds: float = 2.0) -> StageVerdict:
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
    if not verdicts:
        return StageVerdict(path, problems=[f"no objects under {_ROOT} (an empty stage)"])

    errors = _usd_errors(stage)
    for v in verdicts.values():
        mine = [e for e in errors if any(p.startswith(f"{_ROOT}/{v.id}") for p in _error_paths(e))]
        v.checks["usd"] = not mine
        v.notes += [e.GetMessage() for e in mine[:3]]
    static = {i: _object_problems(stage, root.GetChild(i)) for i in verdicts}
    for i, v in verdicts.items():
        v.notes += static[i]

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
        v.checks["physics"] = ok and not static[v.id]
        anchored[v.id] = [
            str(d.body1)
            for d in (d for k, d in mine.values() if k == UsdPhysics.ObjectType.FixedJoint)
            if not str(d.body0)
        ]
        for p in sorted(movable):
            angular, lo, hi = _range(*movable[p])
            name = stage.GetPrimAtPath(p).GetAttribute("scenekit:name")
            name = name.Get() if name and name.HasAuthoredValue() else p.rsplit("/", 1)[-1]
            v.joints[p] = JointCheck(p, name, angular, target(lo, hi), held=bool(anchored[v.id]))

    problems = _simulate(path, stage, verdicts, anchored, seconds)
    return StageVerdict(path, list(verdicts.values()), problems)


def _object_problems(stage, obj) -> list[str]:
    """What a simulator would reject in the object at prim ``obj``, read from
    the stage alone, each as "<prim below the object>: <what>" (see the module doc)."""
    from pxr import Usd, UsdGeom, UsdPhysics

    prims = list(Usd.PrimRange(obj))
    bodies = {p.GetPath() for p in prims if p.HasAPI(UsdPhysics.RigidBodyAPI)}
    problems: list[str] = []
    welded, movable = False, False
    for prim in prims:
        below = prim.GetPath().MakeRelativePath(obj.GetPath())
        where = obj.GetName() if prim == obj else str(below)
        found: list[str] = []
        if prim.IsA(UsdGeom.Xformable):
            m = UsdGeom.Xformable(prim).GetLocalTransformation()
            if not all(math.isfinite(c) for row in m for c in row):
                found.append("its transform is not finite")
        if prim.HasAPI(UsdPhysics.MassAPI):
            found += _mass_problems(UsdPhysics.MassAPI(prim))
        if prim.IsA(UsdPhysics.Joint):
            found += _joint_problems(stage, prim, bodies)
            weld = prim.IsA(UsdPhysics.FixedJoint) and _is_world_weld(prim, bodies)
            welded = welded or (weld and not found)
            movable = movable or not prim.IsA(UsdPhysics.FixedJoint)
        if prim.IsA(UsdGeom.Mesh):
            found += _mesh_problems(UsdGeom.Mesh(prim), prim.HasAPI(UsdPhysics.CollisionAPI))
        problems += [f"{where}: {p}" for p in found]
    marker = obj.GetAttribute("scenekit:fixedBase")
    if marker and marker.HasAuthoredValue():
        fixed_base, why = bool(marker.Get()), "scenekit:fixedBase is true"
    else:  # io/usd.py roots an object without movable joints only when it welds it
        fixed_base = obj.HasAPI(UsdPhysics.ArticulationRootAPI) and not movable
        why = "an articulation root without movable joints is fixed-base"
    if fixed_base and not welded:
        problems.append(f"joints/root: no weld to the world, yet {why}")
    return problems


def _positive(x) -> bool:
    return x is not None and math.isfinite(x) and x > 0


def _mass_problems(api) -> list[str]:
    """Authored mass, inertia, centre of mass and principal axes a simulator rejects."""
    out = []
    mass = api.GetMassAttr()
    if mass.HasAuthoredValue() and not _positive(mass.Get()):
        out.append(f"mass {mass.Get()} kg (must be finite and positive)")
    inertia = api.GetDiagonalInertiaAttr()
    if inertia.HasAuthoredValue() and not all(_positive(c) for c in inertia.Get()):
        out.append(f"diagonal inertia {tuple(inertia.Get())} (must be finite and positive)")
    com = api.GetCenterOfMassAttr()
    if com.HasAuthoredValue() and not all(math.isfinite(c) for c in com.Get()):
        out.append(f"centre of mass {tuple(com.Get())} is not finite")
    axes = api.GetPrincipalAxesAttr()
    if axes.HasAuthoredValue():
        q = axes.Get()
        parts = [q.GetReal(), *q.GetImaginary()]
        if not all(math.isfinite(c) for c in parts) or not any(parts):
            out.append(f"principal axes {tuple(parts)} are not a rotation")
    return out


def _joint_problems(stage, prim, bodies) -> list[str]:
    """An axis token other than X, Y, Z; body0/body1 that name more than one
    prim, no prim, or no rigid body of the object; body1 missing; body0 = body1."""
    from pxr import UsdPhysics

    out = []
    if prim.IsA(UsdPhysics.RevoluteJoint) or prim.IsA(UsdPhysics.PrismaticJoint):
        axis = prim.GetAttribute("physics:axis").Get()
        if axis not in _AXES:
            out.append(f"axis {axis!r} (must be X, Y or Z)")
    joint = UsdPhysics.Joint(prim)
    ends = {}
    for end, rel in (("body0", joint.GetBody0Rel()), ("body1", joint.GetBody1Rel())):
        targets = rel.GetTargets()
        if len(targets) > 1:
            out.append(f"{end} names {len(targets)} prims (one body, or none for the world)")
        elif targets and not stage.GetPrimAtPath(targets[0]):
            out.append(f"{end} <{targets[0]}> names no prim")
        elif targets and targets[0] not in bodies:
            out.append(f"{end} <{targets[0]}> is not a rigid body of this object")
        ends[end] = targets[0] if len(targets) == 1 else None
    if not joint.GetBody1Rel().GetTargets():
        out.append("body1 names no body")
    elif ends["body0"] is not None and ends["body0"] == ends["body1"]:
        out.append("body0 and body1 are the same body")
    return out


def _is_world_weld(prim, bodies) -> bool:
    """A fixed joint from the world (body0 empty) to one of the object's bodies."""
    from pxr import UsdPhysics

    joint = UsdPhysics.Joint(prim)
    body1 = joint.GetBody1Rel().GetTargets()
    return not joint.GetBody0Rel().GetTargets() and len(body1) == 1 and body1[0] in bodies


def _mesh_problems(mesh, collision: bool) -> list[str]:
    """Non-finite points, face indices outside the points, face counts that do
    not add up to the indices; a collision (convex) piece over MAX_HULL_VERTICES points."""
    import numpy as np

    from assetio.collision import MAX_HULL_VERTICES

    points = np.asarray(mesh.GetPointsAttr().Get() or [], dtype=np.float64).reshape(-1, 3)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get() or [], dtype=np.int64)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get() or [], dtype=np.int64)
    out = []
    if not np.isfinite(points).all():
        out.append("points are not finite")
    outside = indices[(indices < 0) | (indices >= len(points))]
    if outside.size:
        out.append(f"face vertex index {outside[0]} outside its {len(points)} points")
    if counts.sum() != indices.size:
        out.append(f"face vertex counts add up to {counts.sum()}, not its {indices.size} indices")
    elif (counts < 3).any():
        out.append("a face of fewer than 3 vertices")
    if collision and len(points) > MAX_HULL_VERTICES:
        out.append(f"{len(points)} points in a convex piece (at most {MAX_HULL_VERTICES})")
    return out


def _range(kind, desc) -> tuple[bool, float | None, float | None]:
    """(angular, lower, upper) of a parsed joint, in radians or metres; the
    bounds are None where it has no finite limits."""
    from pxr import UsdPhysics

    angular = kind == UsdPhysics.ObjectType.RevoluteJoint
    lo, hi = desc.limit.lower, desc.limit.upper
    if not (desc.limit.enabled and math.isfinite(lo) and math.isfinite(hi)):
        return angular, None, None
    return (angular, math.radians(lo), math.radians(hi)) if angular else (angular, lo, hi)


def _simulate(path, stage, verdicts, anchored, seconds) -> list[str]:
    """Run the motion checks on the objects that passed the checks before them
    (the others are left out of a flattened copy, their ``newton`` and
    ``mujoco`` checks None); returns what concerns the stage as a whole: that
    Newton cannot load or run it."""
    left_out = sorted(i for i, v in verdicts.items() if v.failed)
    run = {i: v for i, v in verdicts.items() if i not in left_out}
    for v in verdicts.values():
        v.checks["newton"] = None
    if not run:
        return []
    joints = [j for v in run.values() for j in v.joints.values()]
    with tempfile.TemporaryDirectory(prefix="scenekit-validate-") as tmp:
        try:
            stage_path = _without(stage, left_out, Path(tmp)) if left_out else path
            results = run_newton(stage_path, joints, seconds)
        except Exception as e:  # Newton rejects the stage: one verdict, not one per object
            without = f" (left out, failing the checks before it: {', '.join(left_out)})"
            return [
                f"newton cannot load or simulate the stage{without if left_out else ''}: "
                f"{type(e).__name__}: {e}"
            ]
    for v in run.values():
        notes = [n for j in v.joints.values() for n in j.failures("newton")]
        for run_name, result in zip(("drive", "gravity"), results, strict=True):
            if not result.finite:
                notes.append(f"newton: non-finite body poses ({run_name} run)")
            for b in anchored.get(v.id, []):
                moved = result.body_drift.get(b, 0.0)
                if not moved <= _ANCHOR_TOLERANCE:
                    notes.append(
                        f"newton: {b} is fixed to the world but moved {moved * 1e3:.1f} mm "
                        f"({run_name} run)"
                    )
        v.checks["newton"] = not notes
        v.notes += notes
    for v in run.values():
        _mujoco(path, v, seconds)
    return []


def _mujoco(stage_path: Path, v: ObjectVerdict, seconds: float) -> None:
    """The motion checks of ``v``'s MJCF in MuJoCo, where the build wrote one."""
    mjcf = Path(stage_path).parent / "objects" / v.id / "mjcf" / f"{v.id}.xml"
    if not mjcf.is_file():
        v.notes.append(f"mujoco: not run (no {mjcf.relative_to(Path(stage_path).parent)})")
        return
    try:
        results = run_mujoco(mjcf, v.joints.values(), seconds)
    except Exception as e:
        v.checks["mujoco"] = False
        v.notes.append(f"mujoco: cannot load or simulate {mjcf.name}: {type(e).__name__}: {e}")
        return
    notes = [n for j in v.joints.values() for n in j.failures("mujoco")]
    notes += [
        f"mujoco: non-finite poses ({run_name} run)"
        for run_name, result in zip(("drive", "gravity"), results, strict=True)
        if not result.finite
    ]
    v.checks["mujoco"] = not notes
    v.notes += notes


def _without(stage, ids: list[str], folder: Path) -> Path:
    """The stage flattened into ``folder`` without the objects ``ids``."""
    from pxr import Usd

    layer = stage.Flatten()
    flat = Usd.Stage.Open(layer)
    for i in ids:
        flat.RemovePrim(f"{_ROOT}/{i}")
    out = folder / "stage.usda"
    layer.Export(str(out))
    return out
