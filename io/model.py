"""The articulated-object model every stage of scenekit passes along.

An :class:`ArticulatedObject` is a tree of rigid :class:`Link` s connected by
:class:`Joint` s, URDF-style:

- each link has its own frame; its visual mesh (and collision shapes) are
  expressed in that frame;
- ``joint.origin`` (4x4) maps the parent link's frame to the joint frame, which
  is the child link's frame at q = 0;
- ``joint.axis`` is a unit 3-vector in the joint frame; a revolute joint turns
  about the line through the joint frame's origin (the *pivot*) along it, a
  prismatic joint slides along it;
- limits are ``(lower, upper)`` in radians or metres; fixed and continuous
  joints have none. The rest state q = 0 is the observed state and must lie
  inside the limits.

The root link's frame is the object frame. Everything is frozen and checked at
construction; a broken tree raises :class:`~assetio.errors.ModelError` naming
the object, link or joint at fault.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np
import trimesh

from .errors import ModelError
from .meshio import check_mesh

__all__ = [
    "DEFAULT_DENSITY",
    "DEFAULT_WALL_THICKNESS",
    "MASS_RATIO_CAP",
    "ArticulatedObject",
    "Inertial",
    "Joint",
    "JointType",
    "Link",
]

DEFAULT_DENSITY = 500.0
"""kg/m^3 used when a link gives none: between pine wood and MDF, a fair
average for furniture and appliances made of panels."""

DEFAULT_WALL_THICKNESS = 0.018
"""m: the wall of a hollow part (an 18 mm panel). A link weighs the lighter of its
solid and a shell of its surface this thick (see :attr:`Link.mass_properties`)."""

MASS_RATIO_CAP = 100.0
"""Heaviest over lightest link of one object, at most: lighter links are raised
(see :attr:`ArticulatedObject.inertials`); PhysX and MuJoCo lose accuracy on
joints between bodies of very different mass."""

_MESHLESS_MASS = 1e-3
"""kg given to a link without a mesh (a helper link between two joints)."""

_MIN_THICKNESS = 1e-3
"""m: a flat (zero-volume) mesh is treated as a slab this thick for its mass."""

_REST_TOL = 1e-9


class JointType(enum.StrEnum):
    """How a child link may move relative to its parent."""

    FIXED = "fixed"
    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"
    CONTINUOUS = "continuous"

    @property
    def movable(self) -> bool:
        return self is not JointType.FIXED

    @property
    def angular(self) -> bool:
        """Turns about its axis (revolute or continuous)."""
        return self in (JointType.REVOLUTE, JointType.CONTINUOUS)

    @property
    def limited(self) -> bool:
        """Needs ``(lower, upper)`` limits (revolute or prismatic)."""
        return self in (JointType.REVOLUTE, JointType.PRISMATIC)


def _finite_array(value: Any, shape: tuple[int, ...], where: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ModelError(f"{where}: expected numbers of shape {shape}, got {value!r}") from e
    if arr.shape != shape:
        raise ModelError(f"{where}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{where}: contains a non-finite number (NaN or inf)")
    arr.setflags(write=False)
    return arr


def _check_rigid(T: np.ndarray, where: str) -> None:
    R = T[:3, :3]
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise ModelError(f"{where}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ModelError(f"{where}: rotation part is not a proper rotation (orthonormal, det +1)")


@dataclass(frozen=True, eq=False)
class Inertial:
    """Mass properties of a link, in the link frame.

    Attributes:
        mass: kilograms, > 0.
        com: (3,) centre of mass in the link frame, metres.
        inertia: (3, 3) inertia tensor about the centre of mass, axes of the
            link frame, kg m^2; symmetric positive semi-definite.
    """

    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.eye(3) * 1e-6)

    def __post_init__(self) -> None:
        mass = float(self.mass)
        if not math.isfinite(mass) or mass <= 0:
            raise ModelError(f"inertial.mass: must be a finite number > 0, got {self.mass!r}")
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", _finite_array(self.com, (3,), "inertial.com"))
        inertia = _finite_array(self.inertia, (3, 3), "inertial.inertia")
        if not np.allclose(inertia, inertia.T, atol=1e-9 + 1e-6 * np.abs(inertia).max()):
            raise ModelError("inertial.inertia: must be symmetric")
        if np.linalg.eigvalsh(inertia).min() < -1e-9 * max(1.0, np.abs(inertia).max()):
            raise ModelError("inertial.inertia: must be positive semi-definite")
        object.__setattr__(self, "inertia", inertia)

    def isclose(self, other: Inertial, atol: float = 1e-6) -> bool:
        return (
            abs(self.mass - other.mass) <= atol * max(1.0, self.mass)
            and np.allclose(self.com, other.com, atol=atol)
            and np.allclose(self.inertia, other.inertia, atol=atol * max(1.0, self.mass))
        )


def mesh_inertial(mesh: trimesh.Trimesh, density: float) -> Inertial:
    """Mass properties of a solid of uniform ``density`` bounded by ``mesh``.

    A watertight mesh (``mesh.is_volume``) is used as it is. Otherwise — an
    open, self-intersecting or multi-shell mesh, as reconstructions often are —
    its convex hull stands in for the solid, which overestimates the mass of
    concave shapes (a cabinet body counts as a full box). A flat hull (a panel
    of zero thickness) is treated as a slab of ``_MIN_THICKNESS``.
    """
    solid = mesh if mesh.is_volume else None
    if solid is None:
        try:
            hull = mesh.convex_hull
            if hull.volume > 1e-12:
                solid = hull
        except Exception:  # qhull raises on flat or too-small point sets
            solid = None
    if solid is None:
        return _slab_inertial(mesh, density)
    props = solid.mass_properties
    props_density = density
    mass = float(props.volume) * props_density
    inertia = np.asarray(props.inertia) * (props_density / max(float(props.density), 1e-12))
    return Inertial(mass=mass, com=np.asarray(props.center_mass), inertia=_symmetrise(inertia))


def shell_inertial(mesh: trimesh.Trimesh, density: float, thickness: float) -> Inertial:
    """Mass properties of a thin shell: ``mesh``'s surface, ``thickness`` thick, at ``density``.

    Each triangle is a sheet of mass ``density * thickness * area``; its second
    moment is exact for a triangle (``area / 12 * (sum v v^T + s s^T)``, ``s`` the
    sum of its corners).
    """
    tri = np.asarray(mesh.triangles, dtype=np.float64)  # (F, 3, 3)
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    total = float(area.sum())
    if total <= 1e-12:
        return _slab_inertial(mesh, density)
    com = (area[:, None] * tri.mean(axis=1)).sum(axis=0) / total
    v = tri - com
    s = v.sum(axis=1)
    second = (np.einsum("f,fij,fik->jk", area, v, v) + np.einsum("f,fj,fk->jk", area, s, s)) / 12.0
    mass = density * thickness * total
    second *= density * thickness
    inertia = np.trace(second) * np.eye(3) - second
    return Inertial(mass=mass, com=com, inertia=_symmetrise(inertia))


def _slab_inertial(mesh: trimesh.Trimesh, density: float) -> Inertial:
    lo, hi = mesh.bounds
    extents = np.maximum(hi - lo, _MIN_THICKNESS)
    mass = density * float(np.prod(extents))
    x, y, z = extents
    inertia = mass / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])
    return Inertial(mass=mass, com=(lo + hi) / 2.0, inertia=inertia)


def _symmetrise(m: np.ndarray) -> np.ndarray:
    return (m + m.T) / 2.0


@dataclass(frozen=True, eq=False)
class Link:
    """A rigid part.

    Attributes:
        name: unique within the object.
        mesh: visual surface in the link frame (metres), or None for a helper
            link with no geometry.
        label: semantic class, e.g. ``"door"``, ``"drawer"``, ``"body"``.
        density: kg/m^3, used for the mass when ``inertial`` is not given.
        inertial: explicit mass properties; computed from ``mesh``,
            ``density`` and ``wall_thickness`` when None (see
            :attr:`mass_properties`).
        collision: convex pieces in the link frame, or None to use the convex
            hull of ``mesh`` (see :mod:`assetio.collision`).
        color: RGB in [0, 1] for display, or None for a colour by label.
        wall_thickness: m, the wall of a hollow part; None: always solid.
    """

    name: str
    mesh: trimesh.Trimesh | None = None
    label: str | None = None
    density: float = DEFAULT_DENSITY
    inertial: Inertial | None = None
    collision: tuple[trimesh.Trimesh, ...] | None = None
    color: tuple[float, float, float] | None = None
    wall_thickness: float | None = DEFAULT_WALL_THICKNESS

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"link name must be a non-empty string, got {self.name!r}")
        where = f"link {self.name!r}"
        if self.mesh is not None:
            check_mesh(self.mesh, f"{where}.mesh", ModelError)
        density = float(self.density)
        if not math.isfinite(density) or density <= 0:
            raise ModelError(f"{where}.density: must be a finite number > 0, got {self.density!r}")
        object.__setattr__(self, "density", density)
        if self.wall_thickness is not None:
            wall = float(self.wall_thickness)
            if not math.isfinite(wall) or wall <= 0:
                raise ModelError(
                    f"{where}.wall_thickness: must be a finite number > 0 or None, "
                    f"got {self.wall_thickness!r}"
                )
            object.__setattr__(self, "wall_thickness", wall)
        if self.inertial is not None and not isinstance(self.inertial, Inertial):
            raise ModelError(f"{where}.inertial: expected an Inertial")
        if self.collision is not None:
            pieces = tuple(self.collision)
            for k, piece in enumerate(pieces):
                check_mesh(piece, f"{where}.collision[{k}]", ModelError)
            object.__setattr__(self, "collision", pieces)
        if self.color is not None:
            rgb = _finite_array(self.color, (3,), f"{where}.color")
            object.__setattr__(self, "color", tuple(float(c) for c in rgb))

    @cached_property
    def mass_properties(self) -> Inertial:
        """The link's :class:`Inertial`: the explicit one, else from the mesh.

        From the mesh, the lighter of the solid (:func:`mesh_inertial`) and a
        shell of its surface ``wall_thickness`` thick (:func:`shell_inertial`):
        a carcass or a table is a box of panels, not a block, while a knob or
        a thin panel, whose solid is the lighter, stays solid.
        """
        if self.inertial is not None:
            return self.inertial
        if self.mesh is None:
            m = _MESHLESS_MASS
            return Inertial(mass=m, inertia=np.eye(3) * m * 1e-4)
        solid = mesh_inertial(self.mesh, self.density)
        if self.wall_thickness is None:
            return solid
        shell = shell_inertial(self.mesh, self.density, self.wall_thickness)
        return shell if shell.mass < solid.mass else solid


@dataclass(frozen=True, eq=False)
class Joint:
    """Connects ``child`` to ``parent``.

    Attributes:
        name: unique within the object.
        type: see :class:`JointType`.
        parent, child: link names.
        origin: (4, 4) rigid transform, parent-link frame -> joint frame (the
            child frame at q = 0).
        axis: (3,) direction in the joint frame; normalised at construction.
        limits: ``(lower, upper)`` in rad (revolute) or m (prismatic); None for
            fixed and continuous joints.
    """

    name: str
    type: JointType
    parent: str
    child: str
    origin: np.ndarray = field(default_factory=lambda: np.eye(4))
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    limits: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"joint name must be a non-empty string, got {self.name!r}")
        where = f"joint {self.name!r}"
        try:
            jtype = JointType(self.type)
        except ValueError as e:
            kinds = ", ".join(t.value for t in JointType)
            raise ModelError(f"{where}.type: unknown joint type {self.type!r} ({kinds})") from e
        object.__setattr__(self, "type", jtype)
        if self.parent == self.child:
            raise ModelError(f"{where}: parent and child are the same link {self.parent!r}")
        origin = _finite_array(self.origin, (4, 4), f"{where}.origin")
        _check_rigid(origin, f"{where}.origin")
        object.__setattr__(self, "origin", origin)
        axis = _finite_array(self.axis, (3,), f"{where}.axis")
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            raise ModelError(f"{where}.axis: must be non-zero, got {axis.tolist()}")
        axis = axis / norm
        axis.setflags(write=False)
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "limits", self._check_limits(where))

    def _check_limits(self, where: str) -> tuple[float, float] | None:
        if not self.type.limited:
            if self.limits is not None:
                raise ModelError(f"{where}.limits: a {self.type.value} joint has no limits")
            return None
        if self.limits is None:
            raise ModelError(f"{where}.limits: a {self.type.value} joint needs (lower, upper)")
        lower, upper = (float(v) for v in _finite_array(self.limits, (2,), f"{where}.limits"))
        if lower > upper:
            raise ModelError(f"{where}.limits: lower {lower:g} > upper {upper:g}")
        if not lower - _REST_TOL <= 0.0 <= upper + _REST_TOL:
            raise ModelError(
                f"{where}.limits: rest state q = 0 lies outside [{lower:g}, {upper:g}]"
            )
        return (lower, upper)

    @property
    def pivot(self) -> np.ndarray:
        """(3,) the joint frame's origin in the parent frame (a point on the axis)."""
        return self.origin[:3, 3]

    def isclose(self, other: Joint, atol: float = 1e-6) -> bool:
        if (self.name, self.type, self.parent, self.child) != (
            other.name,
            other.type,
            other.parent,
            other.child,
        ):
            return False
        if (self.limits is None) != (other.limits is None):
            return False
        if self.limits is not None and not np.allclose(self.limits, other.limits, atol=atol):
            return False
        return bool(
            np.allclose(self.origin, other.origin, atol=atol)
            and np.allclose(self.axis, other.axis, atol=atol)
        )


@dataclass(frozen=True, eq=False)
class ArticulatedObject:
    """A kinematic tree of links and joints with exactly one root.

    Attributes:
        name: the object's name (used for file and prim names).
        links: every link, the root among them.
        joints: one joint per non-root link.
        category: object category, e.g. ``"StorageFurniture"``, or None.
        metadata: free-form, read-only (e.g. per-part confidences).
    """

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...] = ()
    category: str | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __reduce__(self):
        # The read-only metadata view does not pickle; rebuild (and re-validate) from a dict,
        # so objects travel to worker processes (process pools, Dask).
        fields = {f: getattr(self, f) for f in ("name", "links", "joints", "category")}
        return (_rebuild, (fields, dict(self.metadata)))

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"object name must be a non-empty string, got {self.name!r}")
        where = f"object {self.name!r}"
        links = tuple(self.links)
        joints = tuple(self.joints)
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))
        if not links:
            raise ModelError(f"{where}: has no links")
        for item, kind in [(x, Link) for x in links] + [(x, Joint) for x in joints]:
            if not isinstance(item, kind):
                raise ModelError(f"{where}: expected a {kind.__name__}, got {type(item).__name__}")
        _unique([link.name for link in links], f"{where}: duplicate link name")
        _unique([joint.name for joint in joints], f"{where}: duplicate joint name")
        names = {link.name for link in links}
        parent_of: dict[str, str] = {}
        for joint in joints:
            for role in ("parent", "child"):
                ref = getattr(joint, role)
                if ref not in names:
                    raise ModelError(
                        f"{where}: joint {joint.name!r}.{role} refers to unknown link {ref!r}"
                    )
            if joint.child in parent_of:
                raise ModelError(
                    f"{where}: link {joint.child!r} is the child of two joints "
                    f"({parent_of[joint.child]!r} and {joint.name!r}); links must form a tree"
                )
            parent_of[joint.child] = joint.name
        roots = [link.name for link in links if link.name not in parent_of]
        if not roots:
            raise ModelError(f"{where}: has no root link (every link is a child: a cycle)")
        if len(roots) > 1:
            raise ModelError(f"{where}: must have exactly one root link, found {roots}")
        reached = {roots[0]}
        frontier = [roots[0]]
        children: dict[str, list[Joint]] = {}
        for joint in joints:
            children.setdefault(joint.parent, []).append(joint)
        while frontier:
            for joint in children.get(frontier.pop(), []):
                reached.add(joint.child)
                frontier.append(joint.child)
        cut = sorted(names - reached)
        if cut:
            raise ModelError(f"{where}: links {cut} form a cycle not connected to the root")

    # --- look-ups -----------------------------------------------------------

    @cached_property
    def _links_by_name(self) -> dict[str, Link]:
        return {link.name: link for link in self.links}

    @cached_property
    def _joints_by_name(self) -> dict[str, Joint]:
        return {joint.name: joint for joint in self.joints}

    @cached_property
    def root(self) -> Link:
        children = {joint.child for joint in self.joints}
        return next(link for link in self.links if link.name not in children)

    def link(self, name: str) -> Link:
        try:
            return self._links_by_name[name]
        except KeyError:
            raise ModelError(f"object {self.name!r}: no link named {name!r}") from None

    def joint(self, name: str) -> Joint:
        try:
            return self._joints_by_name[name]
        except KeyError:
            raise ModelError(f"object {self.name!r}: no joint named {name!r}") from None

    def parent_joint(self, link: str) -> Joint | None:
        """The joint whose child is ``link``; None for the root."""
        return self._parent_joint.get(link)

    @cached_property
    def _parent_joint(self) -> dict[str, Joint]:
        return {joint.child: joint for joint in self.joints}

    @cached_property
    def ordered_joints(self) -> tuple[Joint, ...]:
        """Joints in topological order: a joint's parent link is placed first."""
        order: list[Joint] = []
        frontier = [self.root.name]
        while frontier:
            parent = frontier.pop(0)
            for joint in self.joints:
                if joint.parent == parent:
                    order.append(joint)
                    frontier.append(joint.child)
        return tuple(order)

    @property
    def movable_joints(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.ordered_joints if j.type.movable)

    @property
    def is_articulated(self) -> bool:
        return bool(self.movable_joints)

    def subtree(self, link: str) -> tuple[str, ...]:
        """``link`` and every link below it (what moves when its joint does)."""
        out, stack = [], [link]
        while stack:
            name = stack.pop()
            out.append(name)
            stack += [j.child for j in self.joints if j.parent == name]
        return tuple(out)

    def depth(self) -> int:
        """Number of movable joints on the longest root-to-leaf chain."""
        depth = {self.root.name: 0}
        for joint in self.ordered_joints:
            depth[joint.child] = depth[joint.parent] + int(joint.type.movable)
        return max(depth.values())

    @cached_property
    def inertials(self) -> Mapping[str, Inertial]:
        """Link name -> the mass properties every writer exports: each link's
        :attr:`Link.mass_properties`, a link lighter than the heaviest over
        :data:`MASS_RATIO_CAP` raised to that (its inertia scaled alike)."""
        props = {link.name: link.mass_properties for link in self.links}
        floor = max(p.mass for p in props.values()) / MASS_RATIO_CAP
        out = {}
        for name, p in props.items():
            k = floor / p.mass
            out[name] = p if k <= 1.0 else Inertial(mass=floor, com=p.com, inertia=p.inertia * k)
        return MappingProxyType(out)

    @property
    def mass(self) -> float:
        return sum(p.mass for p in self.inertials.values())

    def isclose(self, other: ArticulatedObject, atol: float = 1e-6) -> bool:
        """Same tree, joints and link geometry within ``atol``."""
        if self.name != other.name or self.category != other.category:
            return False
        if [lk.name for lk in self.links] != [lk.name for lk in other.links]:
            return False
        if sorted(j.name for j in self.joints) != sorted(j.name for j in other.joints):
            return False
        for joint in self.joints:
            if not joint.isclose(other.joint(joint.name), atol):
                return False
        for a, b in zip(self.links, other.links, strict=True):
            if a.label != b.label or (a.mesh is None) != (b.mesh is None):
                return False
            if a.mesh is not None and not _meshes_close(a.mesh, b.mesh, atol):
                return False
            if not a.mass_properties.isclose(b.mass_properties, atol=max(atol, 1e-6)):
                return False
        return True


def _meshes_close(a: trimesh.Trimesh, b: trimesh.Trimesh, atol: float) -> bool:
    return (
        a.vertices.shape == b.vertices.shape
        and np.array_equal(a.faces, b.faces)
        and np.allclose(a.vertices, b.vertices, atol=atol)
    )


def _unique(names: Iterable[str], message: str) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise ModelError(f"{message} {name!r}")
        seen.add(name)


def _rebuild(fields: dict, metadata: dict) -> ArticulatedObject:
    return ArticulatedObject(**fields, metadata=metadata)
