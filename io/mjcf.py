"""MJCF (MuJoCo): write an articulated object as nested bodies with its meshes beside it.

Written layout::

    <dir>/<name>.xml
    <dir>/meshes/<link>_visual.obj          visual geom (group 2, no contacts)
    <dir>/meshes/<link>_collision_<k>.obj   convex collision geoms (group 3)

Each link is a ``<body>`` at its joint origin (the child frame at q = 0) with
an explicit ``<inertial>`` (the object's
:attr:`~assetio.model.ArticulatedObject.inertials`); revolute and continuous
joints become ``hinge``, prismatic ``slide``, with ``range`` for limited ones,
and ``damping``, ``frictionloss``, ``armature`` and ``solimpfriction`` from
:mod:`assetio.physics`; each has a ``<position>`` actuator
``drive_<joint>`` of the drive's stiffness (``ctrl`` is its target, 0 the rest
state; its damping is the joint's). Fixed joints have no joint element. A
fixed-base object's root body hangs from the world at the placement; a free
one gets a ``<freejoint>``. Jointed link pairs, and pairs whose collision
shapes overlap at rest (a knob inside its cabinet's hull), are excluded from contact.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .collision import collision_pieces, overlapping_pairs
from .colors import link_color
from .meshio import save_obj
from .model import ArticulatedObject, JointType, Link
from .naming import safe_names
from .physics import GRAVITY, MUJOCO_FRICTION_SOLIMP, JointDynamics, joint_dynamics
from .placement import Placed
from .transforms import quat_wxyz

__all__ = ["write_mjcf"]


def _vec(v) -> str:
    return " ".join(repr(float(c)) for c in v)


def write_mjcf(
    placed: Placed | ArticulatedObject,
    path: str | os.PathLike,
    *,
    timestep: float = 0.002,
    ground: bool = False,
) -> Path:
    """Write one object as an MJCF model at ``path`` with meshes in ``meshes/`` beside it."""
    if isinstance(placed, ArticulatedObject):
        placed = Placed(placed.name, placed, np.eye(4))
    obj = placed.object
    path = Path(path)
    meshes = path.parent / "meshes"
    meshes.mkdir(parents=True, exist_ok=True)
    names = safe_names([link.name for link in obj.links])

    model, asset, world = _skeleton(obj.name, timestep, ground)
    down = placed.transform[:3, :3].T @ np.array([0.0, 0.0, -GRAVITY])  # in the object frame
    dynamics = joint_dynamics(obj, gravity=down)
    _add_body(world, asset, placed, names, meshes, obj.root.name, placed.transform, 0, dynamics)
    _exclude_contacts(model, obj, names)
    _add_drives(model, obj, dynamics)

    ET.indent(model)
    tmp = path.with_name(f".{path.name}.tmp")
    ET.ElementTree(model).write(tmp, encoding="utf-8")
    os.replace(tmp, path)
    return path


def _skeleton(
    name: str, timestep: float, ground: bool
) -> tuple[ET.Element, ET.Element, ET.Element]:
    """The ``<mujoco>`` element with compiler, options and defaults: (it, its asset, its world)."""
    model = ET.Element("mujoco", model=name)
    ET.SubElement(
        model,
        "compiler",
        angle="radian",
        meshdir="meshes",
        autolimits="true",
        inertiafromgeom="false",
    )
    ET.SubElement(model, "option", timestep=repr(timestep), gravity=f"0 0 {-GRAVITY!r}")
    default = ET.SubElement(model, "default")
    ET.SubElement(default, "geom", condim="3", friction="0.8 0.01 0.001")
    asset = ET.SubElement(model, "asset")
    world = ET.SubElement(model, "worldbody")
    if ground:
        ET.SubElement(world, "geom", name="ground", type="plane", size="10 10 0.1")
    return model, asset, world


def _add_body(
    parent: ET.Element,
    asset: ET.Element,
    placed: Placed,
    names: dict[str, str],
    meshes: Path,
    link_name: str,
    T: np.ndarray,
    index: int,
    dynamics: dict[str, JointDynamics],
) -> None:
    """Add ``link_name``'s body at ``T`` under ``parent``, then its children's, depth first."""
    obj = placed.object
    link = obj.link(link_name)
    body = ET.SubElement(
        parent,
        "body",
        name=names[link_name],
        pos=_vec(T[:3, 3]),
        quat=_vec(quat_wxyz(T[:3, :3])),
    )
    joint = obj.parent_joint(link_name)
    if joint is None and not placed.fixed_base:
        ET.SubElement(body, "freejoint", name=f"{names[link_name]}_free")
    if joint is not None and joint.type is not JointType.FIXED:
        kind = "slide" if joint.type is JointType.PRISMATIC else "hinge"
        dyn = dynamics[joint.name]
        attrs = {
            "name": joint.name,
            "type": kind,
            "axis": _vec(joint.axis),
            "damping": repr(dyn.damping),
            "frictionloss": repr(dyn.friction),
            "armature": repr(dyn.armature),
            "solimpfriction": _vec(MUJOCO_FRICTION_SOLIMP),
        }
        if joint.limits is not None:
            attrs["range"] = _vec(joint.limits)
        ET.SubElement(body, "joint", **attrs)
    inertial = obj.inertials[link_name]
    ET.SubElement(
        body,
        "inertial",
        pos=_vec(inertial.com),
        mass=repr(inertial.mass),
        fullinertia=_vec(inertial.inertia[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]),
    )
    _add_meshes(body, asset, link, names[link.name], index, meshes)
    for k, child in enumerate(j for j in obj.ordered_joints if j.parent == link_name):
        _add_body(
            body, asset, placed, names, meshes, child.child, child.origin, index + k + 1, dynamics
        )


def _add_meshes(
    body: ET.Element, asset: ET.Element, link: Link, stem: str, index: int, meshes: Path
) -> None:
    """Save ``link``'s visual and collision meshes to ``meshes`` and add their geoms to ``body``."""
    if link.mesh is not None:
        save_obj(link.mesh, meshes / f"{stem}_visual.obj")
        ET.SubElement(
            asset, "mesh", name=f"{stem}_visual", file=f"{stem}_visual.obj", inertia="shell"
        )
        rgb = link_color(link, index)
        ET.SubElement(
            body,
            "geom",
            name=f"{stem}_visual",
            type="mesh",
            mesh=f"{stem}_visual",
            contype="0",
            conaffinity="0",
            group="2",
            mass="0",
            rgba=_vec((*rgb, 1)),
        )
    for k, piece in enumerate(collision_pieces(link)):
        save_obj(piece, meshes / f"{stem}_collision_{k}.obj")
        ET.SubElement(
            asset,
            "mesh",
            name=f"{stem}_collision_{k}",
            file=f"{stem}_collision_{k}.obj",
            inertia="shell",
        )
        ET.SubElement(
            body,
            "geom",
            name=f"{stem}_collision_{k}",
            type="mesh",
            mesh=f"{stem}_collision_{k}",
            group="3",
            mass="0",
            rgba="0.5 0.5 0.5 0.3",
        )


def _exclude_contacts(model: ET.Element, obj: ArticulatedObject, names: dict[str, str]) -> None:
    """Exclude jointed link pairs and pairs whose collision shapes overlap at rest."""
    # MuJoCo filters parent-child contacts except where the parent is welded to the world,
    # which is every fixed-base object's root: exclude jointed pairs explicitly.
    pairs = [(j.parent, j.child) for j in obj.joints] + overlapping_pairs(obj)
    if pairs:
        contact = ET.SubElement(model, "contact")
        for a, b in pairs:
            ET.SubElement(contact, "exclude", body1=names[a], body2=names[b])


def _add_drives(model: ET.Element, obj: ArticulatedObject, dynamics: dict[str, JointDynamics]):
    """A position actuator per movable joint at its drive stiffness; ctrl 0 holds the rest."""
    if not dynamics:
        return
    actuator = ET.SubElement(model, "actuator")
    for joint in obj.movable_joints:
        kp = repr(dynamics[joint.name].stiffness)
        ET.SubElement(actuator, "position", name=f"drive_{joint.name}", joint=joint.name, kp=kp)
