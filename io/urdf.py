"""URDF: write an articulated object with its meshes beside it, and read it back.

Written layout::

    <dir>/<name>.urdf
    <dir>/meshes/<link>_visual.obj
    <dir>/meshes/<link>_collision_<k>.obj

Mesh paths in the URDF are relative to the URDF's folder. Semantic labels and
the category travel in ``<scenekit label=...>`` / ``<scenekit category=...>``
elements, which other URDF parsers ignore; a ``<mujoco><compiler .../>``
element lets MuJoCo load the file as it is (keeping paths and visuals).
Masses are the object's :attr:`~assetio.model.ArticulatedObject.inertials`;
every movable joint carries ``<dynamics damping= friction=>`` from
:func:`assetio.physics.joint_dynamics` with the object upright (gravity along
the object's -Z), the same values as its MJCF and USD; URDF has no drive
stiffness or armature. Floats are written with 17 significant digits, so a round trip is exact up to
the OBJ text precision (12 digits).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from .collision import collision_pieces
from .errors import AssetError, FormatError
from .meshio import load_mesh, save_obj
from .model import ArticulatedObject, Inertial, Joint, Link
from .naming import safe_names
from .physics import joint_dynamics
from .transforms import make_transform

__all__ = ["read_urdf", "write_urdf"]

_EFFORT = 1000.0
_VELOCITY = 10.0


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_num(c) for c in v)


def _origin(parent: ET.Element, T: np.ndarray) -> None:
    rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")  # URDF: fixed-axis roll, pitch, yaw
    ET.SubElement(parent, "origin", xyz=_vec(T[:3, 3]), rpy=_vec(rpy))


def write_urdf(obj: ArticulatedObject, path: str | os.PathLike) -> Path:
    """Write ``obj`` to ``path`` (a ``.urdf`` file) and its meshes to ``meshes/`` beside it."""
    path = Path(path)
    mesh_dir = path.parent / "meshes"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    files = safe_names([link.name for link in obj.links])

    robot = ET.Element("robot", name=obj.name)
    mj = ET.SubElement(robot, "mujoco")
    ET.SubElement(
        mj,
        "compiler",
        meshdir=".",
        strippath="false",
        discardvisual="false",
        fusestatic="false",
        balanceinertia="true",
    )
    if obj.category:
        ET.SubElement(robot, "scenekit", category=obj.category)

    for link in obj.links:
        el = ET.SubElement(robot, "link", name=link.name)
        if link.label:
            ET.SubElement(el, "scenekit", label=link.label)
        inertial = obj.inertials[link.name]
        ine = ET.SubElement(el, "inertial")
        _origin(ine, make_transform(translation=inertial.com))
        ET.SubElement(ine, "mass", value=_num(inertial.mass))
        I = inertial.inertia
        ET.SubElement(
            ine,
            "inertia",
            ixx=_num(I[0, 0]),
            ixy=_num(I[0, 1]),
            ixz=_num(I[0, 2]),
            iyy=_num(I[1, 1]),
            iyz=_num(I[1, 2]),
            izz=_num(I[2, 2]),
        )
        if link.mesh is not None:
            rel = f"meshes/{files[link.name]}_visual.obj"
            save_obj(link.mesh, path.parent / rel)
            vis = ET.SubElement(el, "visual")
            _origin(vis, np.eye(4))
            ET.SubElement(ET.SubElement(vis, "geometry"), "mesh", filename=rel)
            if link.color is not None:
                mat = ET.SubElement(vis, "material", name=f"{files[link.name]}_color")
                ET.SubElement(mat, "color", rgba=_vec((*link.color, 1.0)))
        for k, piece in enumerate(collision_pieces(link)):
            rel = f"meshes/{files[link.name]}_collision_{k}.obj"
            save_obj(piece, path.parent / rel)
            col = ET.SubElement(el, "collision")
            _origin(col, np.eye(4))
            ET.SubElement(ET.SubElement(col, "geometry"), "mesh", filename=rel)

    dynamics = joint_dynamics(obj)
    for joint in obj.ordered_joints:
        el = ET.SubElement(robot, "joint", name=joint.name, type=joint.type.value)
        _origin(el, joint.origin)
        ET.SubElement(el, "parent", link=joint.parent)
        ET.SubElement(el, "child", link=joint.child)
        if joint.type.movable:
            ET.SubElement(el, "axis", xyz=_vec(joint.axis))
            limit = {"effort": _num(_EFFORT), "velocity": _num(_VELOCITY)}
            if joint.limits is not None:
                limit.update(lower=_num(joint.limits[0]), upper=_num(joint.limits[1]))
            ET.SubElement(el, "limit", **limit)
            dyn = dynamics[joint.name]
            ET.SubElement(el, "dynamics", damping=_num(dyn.damping), friction=_num(dyn.friction))

    ET.indent(robot)
    tmp = path.with_name(f".{path.name}.tmp")
    ET.ElementTree(robot).write(tmp, encoding="utf-8", xml_declaration=True)
    os.replace(tmp, path)
    return path


# --- reading -----------------------------------------------------------------


def _floats(el: ET.Element | None, attr: str, n: int, default, where: str) -> np.ndarray:
    if el is None or el.get(attr) is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in el.get(attr).split()])
    except ValueError as e:
        raise FormatError(f"{where}: {attr}={el.get(attr)!r} is not {n} numbers") from e
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise FormatError(f"{where}: {attr}={el.get(attr)!r} must be {n} finite numbers")
    return values


def _read_origin(el: ET.Element, where: str) -> np.ndarray:
    origin = el.find("origin")
    xyz = _floats(origin, "xyz", 3, [0, 0, 0], f"{where}.origin")
    rpy = _floats(origin, "rpy", 3, [0, 0, 0], f"{where}.origin")
    return make_transform(Rotation.from_euler("xyz", rpy).as_matrix(), xyz)


def _read_geometry(el: ET.Element, base: Path, where: str) -> trimesh.Trimesh:
    geom = el.find("geometry")
    if geom is None or len(geom) == 0:
        raise FormatError(f"{where}: has no <geometry>")
    shape = geom[0]
    if shape.tag == "mesh":
        filename = shape.get("filename", "")
        if filename.startswith("package://"):
            raise FormatError(f"{where}: package:// paths are not supported ({filename!r})")
        filename = filename.removeprefix("file://")
        mesh = load_mesh(base / filename, where)
        scale = _floats(shape, "scale", 3, [1, 1, 1], where)
        if not np.allclose(scale, 1.0):
            mesh.apply_scale(scale)
    elif shape.tag == "box":
        mesh = trimesh.creation.box(extents=_floats(shape, "size", 3, None, where))
    elif shape.tag == "cylinder":
        mesh = trimesh.creation.cylinder(
            radius=float(shape.get("radius")), height=float(shape.get("length"))
        )
    elif shape.tag == "sphere":
        mesh = trimesh.creation.icosphere(radius=float(shape.get("radius")))
    else:
        raise FormatError(f"{where}: unsupported geometry <{shape.tag}>")
    return mesh.apply_transform(_read_origin(el, where))


def _read_link(el: ET.Element, base: Path, where: str) -> Link:
    name = el.get("name")
    visuals = [
        _read_geometry(v, base, f"{where}.visual[{k}]") for k, v in enumerate(el.findall("visual"))
    ]
    collisions = tuple(
        _read_geometry(c, base, f"{where}.collision[{k}]")
        for k, c in enumerate(el.findall("collision"))
    )
    inertial = None
    ine = el.find("inertial")
    if ine is not None:
        T = _read_origin(ine, f"{where}.inertial")
        m = ine.find("mass")
        t = ine.find("inertia")
        if m is None or t is None:
            raise FormatError(f"{where}.inertial: needs <mass> and <inertia>")
        try:
            g = {k: float(t.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            mass = float(m.get("value"))
        except (TypeError, ValueError) as e:
            raise FormatError(f"{where}.inertial: mass and inertia must be numbers") from e
        I = np.array(
            [
                [g["ixx"], g["ixy"], g["ixz"]],
                [g["ixy"], g["iyy"], g["iyz"]],
                [g["ixz"], g["iyz"], g["izz"]],
            ]
        )
        R = T[:3, :3]
        inertial = Inertial(mass=mass, com=T[:3, 3], inertia=R @ I @ R.T)
    tag = el.find("scenekit")
    mesh = None
    if visuals:
        mesh = visuals[0] if len(visuals) == 1 else trimesh.util.concatenate(visuals)
    color = None
    rgba = el.find("visual/material/color")
    if rgba is not None:
        color = tuple(_floats(rgba, "rgba", 4, None, f"{where}.material")[:3])
    return Link(
        name=name,
        mesh=mesh,
        label=None if tag is None else tag.get("label"),
        inertial=inertial,
        collision=collisions or None,
        color=color,
    )


def _read_joint(el: ET.Element, where: str) -> Joint:
    kind = el.get("type")
    if kind in ("floating", "planar"):
        raise FormatError(f"{where}: {kind} joints are not supported")
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None:
        raise FormatError(f"{where}: needs <parent link=...> and <child link=...>")
    axis = _floats(el.find("axis"), "xyz", 3, [1.0, 0.0, 0.0], f"{where}.axis")
    limits = None
    if kind in ("revolute", "prismatic"):
        lim = el.find("limit")
        if lim is None:
            raise FormatError(f"{where}: a {kind} joint needs <limit lower upper>")
        try:
            limits = (float(lim.get("lower", 0.0)), float(lim.get("upper", 0.0)))
        except ValueError as e:
            raise FormatError(f"{where}.limit: lower and upper must be numbers") from e
    return Joint(
        name=el.get("name"),
        type=kind,
        parent=parent.get("link"),
        child=child.get("link"),
        origin=_read_origin(el, where),
        axis=axis,
        limits=limits,
    )


def read_urdf(path: str | os.PathLike) -> ArticulatedObject:
    """Read a URDF (meshes resolved relative to its folder) into an :class:`ArticulatedObject`."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise FormatError(f"{path}: cannot parse URDF: {e}") from e
    if root.tag != "robot":
        raise FormatError(f"{path}: root element is <{root.tag}>, expected <robot>")
    where = str(path)
    try:
        links = tuple(
            _read_link(el, path.parent, f"{where}: link {el.get('name')!r}")
            for el in root.findall("link")
        )
        joints = tuple(
            _read_joint(el, f"{where}: joint {el.get('name')!r}") for el in root.findall("joint")
        )
        tag = root.find("scenekit")
        return ArticulatedObject(
            name=root.get("name") or path.stem,
            links=links,
            joints=joints,
            category=None if tag is None else tag.get("category"),
        )
    except FormatError:
        raise
    except AssetError as e:
        raise FormatError(f"{where}: {e}") from e
