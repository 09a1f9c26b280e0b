"""Write placed articulated objects as per-object USD assets and one scene stage.

Layout (see docs/usd.md; DESIGN.md, "The USD stage")::

    objects/<id>/<id>.usda      one object, its own asset (build_asset):
      /<id>                     defaultPrim; Xform at the asset's origin; ArticulationRootAPI
        <link>                  Xform: RigidBodyAPI, MassAPI (mass, CoM, inertia)
            visual              Mesh with display colour
            collision_<k>       Mesh, CollisionAPI + MeshCollisionAPI convexHull, guide
        joints/<name>           Revolute/Prismatic/FixedJoint, body0 = parent; DriveAPI,
                                NewtonJointAPI friction/armature (assetio.physics)
        joints/root             FixedJoint world -> root link at the asset's origin
                                (fixed-base objects)

    scene.usda                  every object placed (write_usd):
      /World                    defaultPrim
      /World/PhysicsScene       gravity -Z 9.81
      /World/Ground             plane collider (optional)
      /World/Objects/<id>       references @objects/<id>/<id>.usda@; translate + orient;
        joints/root             over: localPos0/localRot0 = the object's pose

An asset has no PhysicsScene and no ground, and the stage metadata of every
stage (+Z up, metres, kilograms). The object's pose is authored on the
referencing prim, so the asset itself stays at its own origin and can be
spawned anywhere. A fixed-base object's weld to the world is part of its
asset (Isaac Lab's ``fix_root_link`` finds it and enables or disables it); its
world-side frame (``localPos0``/``localRot0``, in world coordinates since
body0 is the world) is the asset's origin there, and ``scene.usda`` overrides
it with the object's pose: whoever places the asset elsewhere sets the same
two attributes to where it put it. The asset's joint friction is computed
for the object's orientation in its scene (gravity in the object frame).

Links are siblings, each placed at its rest pose relative to the object Xform.
UsdPhysics joints turn or slide along one axis of their joint frame; we use
X and rotate both local frames so that X is the joint's axis, so the frames
coincide at q = 0. Revolute limits, drive gains and joint state are written in
degrees (UsdPhysics' convention); everything else in metres and kilograms.
Masses are the object's :attr:`~assetio.model.ArticulatedObject.inertials`;
every movable joint's drive (stiffness, damping, target 0: it holds the rest
state), friction and armature follow :func:`assetio.physics.joint_dynamics`,
friction and armature as ``newton:friction`` / ``newton:armature``
(NewtonJointAPI, what Newton's importer reads) and ``physxJoint:armature``,
and ``mjc:solimpfriction`` (MjcJointAPI).
Names that are not valid prim names are made so, and the original name is
kept in ``scenekit:name``.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdPhysics, UsdSemantics, Vt

from .collision import collision_pieces, overlapping_pairs
from .colors import link_color
from .errors import FormatError
from .kinematics import forward_kinematics
from .model import ArticulatedObject, Inertial, Joint, JointType, Link
from .naming import safe_names
from .physics import MUJOCO_FRICTION_SOLIMP, JointDynamics, joint_dynamics
from .placement import Placed
from .transforms import quat_wxyz, rotation_to

__all__ = ["UsdOptions", "asset_path", "build_asset", "write_usd"]

_RESERVED = {"joints", "visual"}


@dataclass(frozen=True)
class UsdOptions:
    """Choices for :func:`write_usd`.

    Attributes:
        ground: add a static ground plane at z = 0.
        gravity: m/s^2 along -Z.
    """

    ground: bool = True
    gravity: float = 9.81


def _set_pose(xform: UsdGeom.Xformable, T: np.ndarray) -> None:
    xform.ClearXformOpOrder()
    xform.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Vec3d(*map(float, T[:3, 3])))
    w, x, y, z = quat_wxyz(T[:3, :3])
    xform.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(Gf.Quatd(w, x, y, z))


def _quatf(R: np.ndarray) -> Gf.Quatf:
    w, x, y, z = quat_wxyz(R)
    return Gf.Quatf(float(w), float(x), float(y), float(z))


def _vec3f(v) -> Gf.Vec3f:
    return Gf.Vec3f(*(float(c) for c in v))


def _author_mesh(stage: Usd.Stage, path: Sdf.Path, mesh) -> UsdGeom.Mesh:
    prim = UsdGeom.Mesh.Define(stage, path)
    prim.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(mesh.vertices, dtype=np.float32)))
    prim.CreateFaceVertexCountsAttr(
        Vt.IntArray.FromNumpy(np.full(len(mesh.faces), 3, dtype=np.int32))
    )
    prim.CreateFaceVertexIndicesAttr(
        Vt.IntArray.FromNumpy(np.asarray(mesh.faces, dtype=np.int32).ravel())
    )
    prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    lo, hi = mesh.bounds
    prim.CreateExtentAttr(Vt.Vec3fArray([_vec3f(lo), _vec3f(hi)]))
    return prim


def _author_link(
    stage: Usd.Stage, path: Sdf.Path, link: Link, inertial: Inertial, pose: np.ndarray, index: int
) -> None:
    xform = UsdGeom.Xform.Define(stage, path)
    _set_pose(xform, pose)
    prim = xform.GetPrim()
    prim.CreateAttribute("scenekit:name", Sdf.ValueTypeNames.String).Set(link.name)
    if link.label:
        labels = UsdSemantics.LabelsAPI.Apply(prim, "class")
        labels.CreateLabelsAttr([link.label])
    UsdPhysics.RigidBodyAPI.Apply(prim)
    mass_api = UsdPhysics.MassAPI.Apply(prim)
    mass_api.CreateMassAttr(inertial.mass)
    mass_api.CreateCenterOfMassAttr(_vec3f(inertial.com))
    moments, axes = np.linalg.eigh(inertial.inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    mass_api.CreateDiagonalInertiaAttr(_vec3f(np.maximum(moments, 1e-12)))
    mass_api.CreatePrincipalAxesAttr(_quatf(axes))
    if link.mesh is not None:
        visual = _author_mesh(stage, path.AppendChild("visual"), link.mesh)
        visual.CreateDisplayColorAttr([_vec3f(link_color(link, index))])
    for k, piece in enumerate(collision_pieces(link)):
        col = _author_mesh(stage, path.AppendChild(f"collision_{k}"), piece)
        col.CreatePurposeAttr(UsdGeom.Tokens.guide)
        UsdPhysics.CollisionAPI.Apply(col.GetPrim())
        UsdPhysics.MeshCollisionAPI.Apply(col.GetPrim()).CreateApproximationAttr(
            UsdPhysics.Tokens.convexHull
        )


def _author_joint(
    stage: Usd.Stage,
    path: Sdf.Path,
    joint: Joint,
    body0: Sdf.Path,
    body1: Sdf.Path,
    dynamics: JointDynamics | None,
) -> None:
    kind = joint.type
    if kind is JointType.FIXED:
        prim = UsdPhysics.FixedJoint.Define(stage, path)
        align = np.eye(3)
    else:
        prim = (
            UsdPhysics.PrismaticJoint.Define(stage, path)
            if kind is JointType.PRISMATIC
            else UsdPhysics.RevoluteJoint.Define(stage, path)
        )
        prim.CreateAxisAttr(UsdPhysics.Tokens.x)
        align = rotation_to(joint.axis)  # joint frame -> frame whose X is the axis
    prim.CreateBody0Rel().SetTargets([body0])
    prim.CreateBody1Rel().SetTargets([body1])
    prim.CreateLocalPos0Attr(_vec3f(joint.origin[:3, 3]))
    prim.CreateLocalRot0Attr(_quatf(joint.origin[:3, :3] @ align))
    prim.CreateLocalPos1Attr(Gf.Vec3f(0.0, 0.0, 0.0))
    prim.CreateLocalRot1Attr(_quatf(align))
    usd_prim = prim.GetPrim()
    usd_prim.CreateAttribute("scenekit:name", Sdf.ValueTypeNames.String).Set(joint.name)
    if kind is JointType.FIXED:
        return
    if joint.limits is not None:
        lo, hi = joint.limits
        if kind.angular:
            lo, hi = math.degrees(lo), math.degrees(hi)
        prim.CreateLowerLimitAttr(float(lo))
        prim.CreateUpperLimitAttr(float(hi))
    dof = "angular" if kind.angular else "linear"
    per_unit = math.pi / 180.0 if kind.angular else 1.0  # gains per degree
    drive = UsdPhysics.DriveAPI.Apply(usd_prim, dof)
    drive.CreateTypeAttr(UsdPhysics.Tokens.force)
    drive.CreateStiffnessAttr(float(dynamics.stiffness * per_unit))
    drive.CreateDampingAttr(float(dynamics.damping * per_unit))
    drive.CreateTargetPositionAttr(0.0)
    drive.CreateTargetVelocityAttr(0.0)
    # PhysicsJointStateAPI belongs to PhysxSchema, which usd-core lacks: apply it by name.
    usd_prim.AddAppliedSchema(f"PhysicsJointStateAPI:{dof}")
    usd_prim.CreateAttribute(f"state:{dof}:physics:position", Sdf.ValueTypeNames.Float).Set(0.0)
    usd_prim.CreateAttribute(f"state:{dof}:physics:velocity", Sdf.ValueTypeNames.Float).Set(0.0)
    # friction (N m or N) and armature (kg m^2 or kg) are per joint, not per degree
    for schema, attr, value in (
        ("NewtonJointAPI", "newton:friction", dynamics.friction),
        ("NewtonJointAPI", "newton:armature", dynamics.armature),
        ("PhysxJointAPI", "physxJoint:armature", dynamics.armature),
    ):
        usd_prim.AddAppliedSchema(schema)
        usd_prim.CreateAttribute(attr, Sdf.ValueTypeNames.Float).Set(float(value))
    # friction as a near-hard constraint in MuJoCo-based solvers (Newton's included)
    usd_prim.AddAppliedSchema("MjcJointAPI")
    solimp = usd_prim.CreateAttribute("mjc:solimpfriction", Sdf.ValueTypeNames.DoubleArray)
    solimp.SetVariability(Sdf.VariabilityUniform)
    solimp.Set(Vt.DoubleArray(MUJOCO_FRICTION_SOLIMP))


def _author_object(stage: Usd.Stage, path: Sdf.Path, placed: Placed, gravity: float) -> None:
    """The object at ``path``, in its own frame: links at rest, joints, the weld at the origin."""
    obj: ArticulatedObject = placed.object
    prim = UsdGeom.Xform.Define(stage, path).GetPrim()
    prim.CreateAttribute("scenekit:name", Sdf.ValueTypeNames.String).Set(obj.name)
    if obj.category:
        prim.CreateAttribute("scenekit:category", Sdf.ValueTypeNames.String).Set(obj.category)
    # what the object is meant to be, so that `scenekit validate` can tell a
    # fixed-base object whose weld is missing from a floating one
    prim.CreateAttribute("scenekit:fixedBase", Sdf.ValueTypeNames.Bool).Set(bool(placed.fixed_base))
    if obj.is_articulated or placed.fixed_base:
        # a rigid object welded to the world is a one-body articulation: simulators
        # then keep its root joint inside an articulation rather than loose
        UsdPhysics.ArticulationRootAPI.Apply(prim)

    link_names = safe_names([link.name for link in obj.links], reserved=_RESERVED)
    rest = forward_kinematics(obj)
    for index, link in enumerate(obj.links):
        link_path = path.AppendChild(link_names[link.name])
        _author_link(stage, link_path, link, obj.inertials[link.name], rest[link.name], index)

    # jointed pairs are filtered by simulators already; overlapping others explicitly
    for a, b in overlapping_pairs(obj):
        UsdPhysics.FilteredPairsAPI.Apply(stage.GetPrimAtPath(path.AppendChild(link_names[a])))
        UsdPhysics.FilteredPairsAPI(
            stage.GetPrimAtPath(path.AppendChild(link_names[a]))
        ).GetFilteredPairsRel().AddTarget(path.AppendChild(link_names[b]))

    joints_path = path.AppendChild("joints")
    UsdGeom.Scope.Define(stage, joints_path)
    joint_names = safe_names([joint.name for joint in obj.joints], reserved={"root"})
    down = placed.transform[:3, :3].T @ np.array([0.0, 0.0, -gravity])  # in the object frame
    dynamics = joint_dynamics(obj, gravity=down)
    for joint in obj.ordered_joints:
        _author_joint(
            stage,
            joints_path.AppendChild(joint_names[joint.name]),
            joint,
            path.AppendChild(link_names[joint.parent]),
            path.AppendChild(link_names[joint.child]),
            dynamics.get(joint.name),
        )
    if placed.fixed_base:
        fixed = UsdPhysics.FixedJoint.Define(stage, joints_path.AppendChild("root"))
        fixed.CreateBody1Rel().SetTargets([path.AppendChild(link_names[obj.root.name])])
        fixed.CreateLocalPos0Attr(Gf.Vec3f(0.0, 0.0, 0.0))  # the asset's origin (module doc)
        fixed.CreateLocalRot0Attr(Gf.Quatf(1.0))
        fixed.CreateLocalPos1Attr(Gf.Vec3f(0.0, 0.0, 0.0))
        fixed.CreateLocalRot1Attr(Gf.Quatf(1.0))


def _new_stage(layer: Sdf.Layer | None = None) -> Usd.Stage:
    stage = Usd.Stage.Open(layer) if layer is not None else Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    return stage


def asset_path(object_id: str) -> str:
    """Where ``scene.usda`` finds the object ``object_id``'s asset, relative to itself."""
    return f"objects/{object_id}/{object_id}.usda"


def build_asset(placed: Placed, gravity: float = 9.81) -> Usd.Stage:
    """An in-memory stage of one object alone, its root ``/<id>`` the defaultPrim
    (see the module doc); ``gravity`` (m/s^2 along the scene's -Z) sets the
    joint friction that holds its parts."""
    stage = _new_stage()
    path = Sdf.Path.absoluteRootPath.AppendChild(placed.id)
    _author_object(stage, path, placed, gravity)
    stage.SetDefaultPrim(stage.GetPrimAtPath(path))
    return stage


def _spec_attr(spec: Sdf.PrimSpec, name: str, kind, value, uniform: bool = False) -> None:
    variability = Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying
    Sdf.AttributeSpec(spec, name, kind, variability).default = value


def _reference(layer: Sdf.Layer, path: Sdf.Path, placed: Placed) -> None:
    """``path`` referencing the object's asset, at its pose, its weld where it stands."""
    spec = Sdf.CreatePrimInLayer(layer, path)
    spec.specifier = Sdf.SpecifierDef
    spec.typeName = "Xform"
    spec.referenceList.Prepend(Sdf.Reference(asset_path(placed.id)))
    T = placed.transform
    w, x, y, z = (float(c) for c in quat_wxyz(T[:3, :3]))
    _spec_attr(
        spec, "xformOp:translate", Sdf.ValueTypeNames.Double3, Gf.Vec3d(*map(float, T[:3, 3]))
    )
    _spec_attr(spec, "xformOp:orient", Sdf.ValueTypeNames.Quatd, Gf.Quatd(w, x, y, z))
    ops = Vt.TokenArray(["xformOp:translate", "xformOp:orient"])
    _spec_attr(spec, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, ops, uniform=True)
    if placed.fixed_base:  # body0 is the world: its frame is in world coordinates
        weld = Sdf.CreatePrimInLayer(layer, path.AppendPath(Sdf.Path("joints/root")))
        _spec_attr(weld, "physics:localPos0", Sdf.ValueTypeNames.Point3f, _vec3f(T[:3, 3]))
        _spec_attr(weld, "physics:localRot0", Sdf.ValueTypeNames.Quatf, _quatf(T[:3, :3]))


def _scene_layer(placed: Sequence[Placed], options: UsdOptions) -> Sdf.Layer:
    """The scene stage's layer: /World, its physics scene and ground, a reference per object."""
    layer = Sdf.Layer.CreateAnonymous(".usda")  # held here: a stage holds its layers weakly
    stage = _new_stage(layer)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    scene = UsdPhysics.Scene.Define(stage, "/World/PhysicsScene")
    scene.CreateGravityDirectionAttr(Gf.Vec3f(0.0, 0.0, -1.0))
    scene.CreateGravityMagnitudeAttr(options.gravity)
    if options.ground:
        ground = UsdGeom.Plane.Define(stage, "/World/Ground")
        ground.CreateAxisAttr("Z")
        ground.CreateWidthAttr(20.0)
        ground.CreateLengthAttr(20.0)
        ground.CreatePurposeAttr(UsdGeom.Tokens.guide)
        UsdPhysics.CollisionAPI.Apply(ground.GetPrim())
    objects = Sdf.Path("/World/Objects")
    UsdGeom.Scope.Define(stage, objects)
    del stage  # the references are authored on the layer alone: a stage would open each asset
    for p in placed:
        _reference(layer, objects.AppendChild(p.id), p)
    return layer


def _export(layer: Sdf.Layer, path: Path) -> None:
    """``layer`` at ``path``, mode 0644, whole or not at all (written beside it, renamed)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        if not layer.Export(tmp):
            raise FormatError(f"{path}: USD export failed")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_usd(
    objects: Placed | ArticulatedObject | Sequence[Placed | ArticulatedObject],
    path: str | os.PathLike,
    options: UsdOptions | None = None,
) -> Path:
    """Write ``objects`` as one USD stage at ``path`` (.usda or .usd/.usdc) and
    each object as its own asset beside it, at :func:`asset_path` (see the
    module doc); returns ``path``.

    A bare :class:`ArticulatedObject` is placed at the origin with a fixed base.
    Each file appears whole or not at all: it is written beside its
    destination and renamed into place; the assets come first, so the stage
    never names one that is not there. Files are 0644, new folders 0755.
    """
    options = options or UsdOptions()
    if isinstance(objects, (Placed, ArticulatedObject)):
        objects = [objects]
    placed = [o if isinstance(o, Placed) else Placed(o.name, o, np.eye(4)) for o in objects]
    ids = [p.id for p in placed]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise FormatError(f"write_usd: duplicate object ids {dupes}")
    path = Path(path)
    made: list[Path] = []
    try:
        for p in placed:
            target = path.parent / asset_path(p.id)
            stage = build_asset(p, options.gravity)
            made += _mkdirs(target.parent)
            _export(stage.GetRootLayer(), target)
        made += _mkdirs(path.parent)
        _export(_scene_layer(placed, options), path)
    except BaseException:
        for folder in reversed(made):  # the folders this call made, where left empty
            try:
                folder.rmdir()
            except OSError:
                pass
        raise
    return path


def _mkdirs(folder: Path) -> list[Path]:
    """Make ``folder`` and its missing parents, 0755; returns those made, outermost first."""
    missing = [f for f in (folder, *folder.parents) if not f.exists()][::-1]
    for f in missing:
        f.mkdir(exist_ok=True)
        os.chmod(f, 0o755)
    return missing
