"""Load a PartNet-Mobility object folder into an :class:`~assetio.ArticulatedObject`.

A folder holds ``mobility.urdf`` (links ``base``, ``link_N``; meshes under
``textured_objs/``), ``mobility_v2.json`` (the annotation per part),
``semantics.txt`` (``link_N joint_kind label``) and ``meta.json``
(``model_cat``). How the loader reads them:

- **Joint types** come from ``mobility.urdf``, which is authoritative (types
  that redistributors froze to ``fixed`` were restored there).
- **Labels** come from ``semantics.txt`` (``rotation_door``, ``drawer``,
  ``furniture_body``, ...). A ``link_N_helper`` gets the label of ``link_N``;
  a link that ``semantics.txt`` leaves out gets the name of its first visual
  without the ``-N`` suffix (``handle-3`` -> ``handle``); ``base`` has none.
- **Slide-and-turn parts** (bottle caps) keep the URDF's chain: prismatic
  parent -> ``link_N_helper`` (no mesh) -> continuous ``link_N``.
- **Rest outside the limits** (Bottle_3763's cap: prismatic [-0.108,
  -0.008]): q = 0 must be a reachable state, so the joint origin is moved to
  the nearest limit ``q0`` (``origin @ motion(q0)``) and the limits shift by
  ``-q0``. The set of reachable poses is unchanged; the rest pose becomes the
  nearest reachable one (the cap moves by 8 mm). ``metadata["rest_shift"]``
  records ``q0`` per joint.
- **Frames and units**: raw OBJs are Y-up and the URDF's fixed joint from
  ``base`` turns them Z-up, so the object frame is the URDF's ``base`` frame
  (+Z up). Objects are not in metres (roughly 1-2 units), so by default the
  object is normalised to the canonical frame (bbox centre, longest side 1)
  and turned a quarter turn about +Z, so that its front, which faces -X in
  the URDF frame, faces -Y as the procedural objects' do;
  ``metadata["canonical_transform"]`` is the (4, 4) map from the URDF frame.
- **Meshes**: each link is the concatenation of its visuals' OBJs, placed by
  the visual origin and the mesh ``scale``; materials and textures are not
  read (not needed for geometry, and they dominate load time).
"""

from __future__ import annotations

import json
import logging
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from assetio import ArticulatedObject, Joint, JointType, Link, ModelError
from assetio.kinematics import joint_motion
from assetio.transforms import axis_angle, make_transform

from .errors import PartNetError
from .observation import canonicalize, transform_object

__all__ = ["load_partnet", "partnet_folders"]

log = logging.getLogger(__name__)

_JOINT_TYPES = {t.value: t for t in JointType}


def partnet_folders(root: str | Path) -> list[Path]:
    """Every object folder (one holding ``mobility.urdf``) directly under ``root``, sorted."""
    return sorted(p.parent for p in Path(root).glob("*/mobility.urdf"))


def _floats(text: str | None, n: int, default: float, where: str) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError as e:
        raise PartNetError(f"{where}: expected {n} numbers, got {text!r}") from e
    if values.shape != (n,) and not (n == 3 and values.shape == (1,)):
        raise PartNetError(f"{where}: expected {n} numbers, got {text!r}")
    return np.broadcast_to(values, (n,)).copy()


def _origin(element: ET.Element | None, where: str) -> np.ndarray:
    if element is None:
        return np.eye(4)
    xyz = _floats(element.get("xyz"), 3, 0.0, f"{where} origin xyz")
    rpy = _floats(element.get("rpy"), 3, 0.0, f"{where} origin rpy")
    # URDF: roll about X, then pitch about Y, then yaw about Z, all fixed axes
    return make_transform(Rotation.from_euler("xyz", rpy).as_matrix(), xyz)


def _read_semantics(path: Path) -> dict[str, str]:
    labels = {}
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 3:
            raise PartNetError(f"{path}: line {n}: expected 'link kind label', got {line!r}")
        labels[fields[0]] = fields[2]
    return labels


def _load_obj(path: Path, scale: np.ndarray, where: str) -> trimesh.Trimesh | None:
    if not path.is_file():
        raise PartNetError(f"{where}: mesh file {path} not found")
    try:
        mesh = trimesh.load(path, force="mesh", skip_materials=True, process=False)
    except Exception as e:
        raise PartNetError(f"{where}: cannot read {path} ({e})") from e
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        log.warning("%s: %s has no faces; skipped", where, path)
        return None
    if not np.allclose(scale, 1.0):
        mesh.apply_scale(scale)
    return mesh


def _link(element: ET.Element, folder: Path, labels: dict[str, str], where: str) -> Link:
    name = element.get("name")
    if not name:
        raise PartNetError(f"{where}: a <link> has no name")
    pieces, first_visual = [], None
    for k, visual in enumerate(element.findall("visual")):
        vwhere = f"{where}: link {name!r} visual {k}"
        first_visual = first_visual or visual.get("name")
        mesh_el = visual.find("geometry/mesh")
        if mesh_el is None or not mesh_el.get("filename"):
            raise PartNetError(f"{vwhere}: only <mesh filename=...> geometry is supported")
        scale = _floats(mesh_el.get("scale"), 3, 1.0, f"{vwhere} mesh scale")
        mesh = _load_obj(folder / mesh_el.get("filename"), scale, vwhere)
        if mesh is not None:
            pieces.append(mesh.apply_transform(_origin(visual.find("origin"), vwhere)))
    label = labels.get(name)
    helper = re.fullmatch(r"(.+)_helper", name)
    if label is None and helper:
        label = labels.get(helper.group(1))
    if label is None and first_visual:
        label = re.sub(r"-\d+$", "", first_visual)
    mesh = trimesh.util.concatenate(pieces) if pieces else None
    return Link(name, mesh, label=label)


def _joint(element: ET.Element, where: str) -> tuple[Joint, float]:
    name = element.get("name") or "?"
    where = f"{where}: joint {name!r}"
    kind = element.get("type")
    if kind not in _JOINT_TYPES:
        raise PartNetError(f"{where}: joint type {kind!r} is not supported")
    jtype = _JOINT_TYPES[kind]
    parent, child = element.find("parent"), element.find("child")
    if parent is None or child is None:
        raise PartNetError(f"{where}: needs <parent link=...> and <child link=...>")
    origin = _origin(element.find("origin"), where)
    axis_el = element.find("axis")
    axis = _floats(None if axis_el is None else axis_el.get("xyz"), 3, 0.0, f"{where} axis")
    if axis_el is None:
        axis = np.array([1.0, 0.0, 0.0])  # the URDF default
    limits, shift = None, 0.0
    if jtype.limited:
        limit = element.find("limit")
        if limit is None or limit.get("lower") is None or limit.get("upper") is None:
            raise PartNetError(f"{where}: a {kind} joint needs <limit lower=... upper=...>")
        lower, upper = float(limit.get("lower")), float(limit.get("upper"))
        if lower > upper:
            raise PartNetError(f"{where}: limit lower {lower:g} > upper {upper:g}")
        shift = float(np.clip(0.0, lower, upper))
        limits = (lower - shift, upper - shift)
    try:
        joint = Joint(name, jtype, parent.get("link"), child.get("link"), origin, axis, limits)
    except ModelError as e:
        raise PartNetError(f"{where}: {e}") from e
    if shift:
        # q = 0 lies outside the limits: move the origin to the nearest limit
        moved = joint.origin @ joint_motion(joint, shift)
        joint = Joint(name, jtype, joint.parent, joint.child, moved, joint.axis, limits)
    return joint, shift


def load_partnet(folder: str | Path, canonical: bool = True) -> ArticulatedObject:
    """The object in a PartNet-Mobility folder (see the module doc for the quirks handled).

    With ``canonical`` (the default) the object is normalised to the canonical
    frame, front towards -Y; otherwise it stays in the URDF's units and frame.
    """
    folder = Path(folder)
    urdf = folder / "mobility.urdf"
    if not urdf.is_file():
        raise PartNetError(f"{folder}: no mobility.urdf")
    try:
        robot = ET.parse(urdf).getroot()
    except ET.ParseError as e:
        raise PartNetError(f"{urdf}: not valid XML ({e})") from e
    semantics = folder / "semantics.txt"
    labels = _read_semantics(semantics) if semantics.is_file() else {}
    meta = _read_json(folder / "meta.json")
    category = meta.get("model_cat") if isinstance(meta, dict) else None

    links = tuple(_link(el, folder, labels, str(urdf)) for el in robot.findall("link"))
    joints, shifts = [], {}
    for el in robot.findall("joint"):
        joint, shift = _joint(el, str(urdf))
        joints.append(joint)
        if shift:
            shifts[joint.name] = shift
            log.info(
                "%s: joint %r rest shifted to %g to lie inside its limits", urdf, joint.name, shift
            )
    metadata: dict[str, Any] = {"source": str(folder), "rest_shift": shifts}
    parts = _read_json(folder / "mobility_v2.json")
    if isinstance(parts, list):
        metadata["partnet_parts"] = {
            f"link_{p['id']}": p.get("name") for p in parts if isinstance(p, dict) and "id" in p
        }
    try:
        obj = ArticulatedObject(folder.name, links, tuple(joints), category, metadata)
    except ModelError as e:
        raise PartNetError(f"{urdf}: {e}") from e
    if not canonical:
        return obj
    # PartNet-Mobility fronts face -X in the URDF frame; ours face -Y
    turn = make_transform(axis_angle([0.0, 0.0, 1.0], np.pi / 2))
    obj, T = canonicalize(transform_object(obj, turn))
    return ArticulatedObject(
        obj.name,
        obj.links,
        obj.joints,
        obj.category,
        {**obj.metadata, "canonical_transform": T @ turn},
    )


def _read_json(path: Path) -> Any:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise PartNetError(f"{path}: not valid JSON ({e})") from e
