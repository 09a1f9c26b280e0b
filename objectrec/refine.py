"""Joints a simulator can trust: each predicted joint checked and corrected by the geometry.

A network's axis a few degrees off makes a door swing through its frame or a
drawer slide into the carcass, and a joint a few degrees off level drifts open
under gravity. :func:`refine` takes any reconstructor's result (the network is
untouched) and, per movable joint, in this order, each step a function that
:class:`RefineConfig` can turn off for an ablation:

1. :func:`snap_axis`: the axis onto the nearest of the object's dominant
   directions when within :attr:`RefineConfig.snap_degrees`: the base's own
   frame first (its footprint laid square about +Z,
   :func:`objectrec.model.orient.level_angle`, and +Z itself), else the
   moving part's principal axes, else, for a prismatic joint, the part's
   outward normal (its faces' mean normal).
2. :func:`place_pivot`: a hinge onto the part's edge that the predicted
   pivot is nearest to (the rectangle around the part seen along the axis:
   the side nearest the pivot, at whichever of its two corners the sweep
   prefers); a knob's axis (a continuous joint, or a pivot nearer the part's
   centre than its sides) through the part's centre; only within
   :attr:`RefineConfig.pivot_reach` of the prediction.
3. :func:`sweep`: the part moved through its range in
   :attr:`RefineConfig.steps` steps, for each sign of motion (and hinge
   corner), and its surface points tested against the object at rest:
   penetration is how deep a moved point lies inside the object's surface
   (open3d's ``RaycastingScene``: distance to the surface, inside decided by
   ray parity, so that the user's non-watertight, multi-piece meshes work),
   counting only points that have left the part's own place at rest
   (:class:`Occupancy`: a supermajority of nine rays decides inside, since
   one ray's parity misreads open-fronted carcasses). The direction that
   moves furthest before penetrating more than :attr:`RefineConfig.tolerance`
   wins (on a tie, the one that takes the part furthest from the base); a
   one-sided range is cut where penetration starts, a two-sided one (a
   swivel, a lever, a lid resting half open) on each side on its own, swept
   out from rest (its sense and pivot kept); a drawer's travel is extended
   to its own depth along the axis, capped at
   :attr:`RefineConfig.drawer_share` of the object's depth (a part that shows
   only its front keeps its predicted travel: the mesh does not say how deep
   its box is). A continuous joint (a wheel, a knob) is spun through the
   sixths of a turn (:data:`SPIN_STATES`): one whose part enters the object
   is turned onto the first dominant direction (the base's frame, then the
   part's principal axes, nearest first) that it is round about and spins
   about freely, a wheel's axle, and is reported failing if there is none.
4. the report: per joint, the snap applied, the pivot's move, penetration at
   25 / 50 / 100 % of the final range (a continuous joint's: of its turn) and
   a verdict (``ok``, ``cut``: the range was shortened, ``fails``: it still
   penetrates, ``immobile``: it cannot move at all without penetrating; a
   limited joint's last two keep the prediction, a continuous one's its
   snap and pivot, and are reported, never silently fixed), in the result's
   ``metadata["refinement"]`` (:data:`REFINEMENT_KEY`).

The part is swept against the whole object at rest, its own place included
(a point that leaves the part's surface and lands inside its own volume
counts): a part given a few of the base's faces (a lever with its slot's
walls) is caught turning them through the base. A two-sided revolute range
about a plausible axis (snapped onto a dominant direction, or within
:attr:`RefineConfig.snap_degrees` of the object's own frame) is swept
against the rest of the object only: a swivel (a lamp's head, a spout, a
lid's hinge edge) turns through its own place at rest, which the whole
would read as penetration.

Signed distance was chosen over an occupancy grid of the fused observation
because it works on whatever mesh the result carries (the user's own faces,
not a re-observation) and gives a depth, not just inside/outside, so the
tolerance is a length.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from assetio import ArticulatedObject, Joint, JointType, forward_kinematics, link_meshes
from objectrec.model.orient import level_angle, rotation_z
from objectrec.protocol import REFINEMENT_KEY

__all__ = [
    "REFINEMENT_KEY",
    "JointReport",
    "RefineConfig",
    "place_pivot",
    "refine",
    "snap_axis",
    "sweep",
]

REFINE_STEPS = ("snap", "pivot", "sweep")
"""The steps of :func:`refine`, in order; each a :class:`RefineConfig` switch."""


@dataclass(frozen=True)
class RefineConfig:
    """Which steps :func:`refine` takes, and their tolerances."""

    snap: bool = True
    pivot: bool = True
    sweep: bool = True
    snap_degrees: float = 15.0
    """An axis within this angle of a dominant direction is snapped onto it."""
    pivot_reach: float = 0.1
    """A pivot moves onto the part's edge only if the edge is this near (a share
    of the object's longest side): further, the geometry does not confirm it."""
    tolerance: float = 0.01
    """Penetration allowed, as a share of the object's longest side (1 %)."""
    steps: int = 12
    """States per swept range (the first at 1/steps of it)."""
    points: int = 400
    """Surface points of the moving part that are swept."""
    share: float = 0.1
    """A state penetrates when this share of the part's points lies deeper
    than ``tolerance`` inside the object: a few faces given to the wrong part
    (a strip of the carcass labelled door) do not stop a door."""
    drawer_share: float = 0.9
    """A drawer's travel is at most this share of the object's depth along its axis."""
    seed: int = 0


@dataclass
class JointReport:
    """What :func:`refine` did to one joint, and whether it is now possible."""

    snap_degrees: float = 0.0
    pivot_moved: float = 0.0
    """Metres the pivot moved."""
    reversed: bool = False
    limits_before: tuple[float, float] | None = None
    limits: tuple[float, float] | None = None
    penetration: dict[str, float] = dataclasses.field(default_factory=dict)
    """``{"25", "50", "100"}``: deepest penetration at that share of the range,
    as a share of the object's longest side."""
    verdict: str = "ok"

    def as_dict(self) -> dict:
        out = dataclasses.asdict(self)
        for key in ("limits_before", "limits"):
            out[key] = None if out[key] is None else [float(v) for v in out[key]]
        return out

    @property
    def passes(self) -> bool:
        return self.verdict in ("ok", "cut")


def refine_steps(spec: str) -> tuple[str, ...]:
    """The steps named in ``spec`` (comma separated; ``""`` or ``"none"``: none),
    a ``ValueError`` naming any other."""
    if not isinstance(spec, str):
        raise ValueError(f"refine: expected steps separated by commas, got {spec!r}")
    names = [s.strip() for s in spec.split(",") if s.strip() and s.strip() != "none"]
    if bad := [n for n in names if n not in REFINE_STEPS]:
        raise ValueError(f"refine: unknown step(s) {bad}; the steps are {', '.join(REFINE_STEPS)}")
    return tuple(n for n in REFINE_STEPS if n in names)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _principal_axes(points: np.ndarray) -> np.ndarray:
    """(3, 3) rows: the principal directions of ``points``."""
    centred = points - points.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return vt


def _dominant_directions(base: np.ndarray, part: np.ndarray) -> list[np.ndarray]:
    """Groups of unit candidate directions, first the first: the base's frame
    (its footprint laid square about +Z, and +Z), then the part's principal axes."""
    frame = rotation_z(-level_angle(base)) if len(base) >= 3 else np.eye(3)
    groups = [np.array([frame[:, 0], frame[:, 1], [0.0, 0.0, 1.0]])]
    if len(part) >= 4:
        groups.append(_principal_axes(part))
    return groups


def snap_axis(
    axis: np.ndarray, groups: list[np.ndarray], max_degrees: float
) -> tuple[np.ndarray, float]:
    """(axis, degrees): ``axis`` onto the nearest candidate (either sense, its
    own sense kept) of the first group (K, 3) that has one within
    ``max_degrees``, and the angle it turned; ``axis`` itself if none has."""
    axis = _unit(np.asarray(axis, dtype=np.float64))
    for candidates in groups:
        cos = np.asarray(candidates) @ axis
        k = int(np.argmax(np.abs(cos)))
        angle = math.degrees(math.acos(min(1.0, abs(float(cos[k])))))
        if angle <= max_degrees:
            return _unit(candidates[k] * np.sign(cos[k] or 1.0)), angle
    return axis, 0.0


def _plane_basis(axis: np.ndarray) -> np.ndarray:
    """(2, 3): two unit vectors perpendicular to ``axis`` and to each other."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = _unit(np.cross(axis, helper))
    return np.stack([u, np.cross(axis, u)])


def place_pivot(
    points: np.ndarray, axis: np.ndarray, pivot: np.ndarray, knob: bool
) -> list[np.ndarray]:
    """Candidate pivots (best first) for a hinge about ``axis`` near ``pivot``:
    the two corners of the side of the part's rectangle (seen along ``axis``,
    trimesh's ``oriented_bounds_2D``, its sides at the 2nd and 98th
    percentiles of the points) nearest ``pivot``, or, for a knob (or a
    pivot nearer the part's centre than to every side), the part's centre;
    each moved along the axis to the level of ``pivot``."""
    basis = _plane_basis(axis)
    flat = points @ basis.T
    p2 = basis @ pivot
    along = float(pivot @ axis)

    def lift(q2: np.ndarray) -> np.ndarray:
        return q2 @ basis + along * axis

    centre2 = 0.5 * (flat.min(0) + flat.max(0))
    try:
        to_rect, _ = trimesh.bounds.oriented_bounds_2D(flat)
    except Exception:  # a degenerate (collinear) cross-section
        return [lift(centre2)]
    # the rectangle's sides at the 2nd and 98th percentiles of the points: a few
    # faces given to the wrong part do not move the hinge off the part's edge
    local = np.c_[flat, np.ones(len(flat))] @ np.asarray(to_rect).T
    lo, hi = np.percentile(local[:, :2], [2.0, 98.0], axis=0)
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    back = np.linalg.inv(to_rect)
    corners = (np.c_[corners, np.ones(4)] @ back.T)[:, :2]
    centre2 = (np.r_[(lo + hi) / 2, 1.0] @ back.T)[:2]
    sides = [(corners[i], corners[(i + 1) % 4]) for i in range(4)]

    def distance(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        t = np.clip((q - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-18), 0.0, 1.0)
        return float(np.linalg.norm(q - (a + t * (b - a))))

    near = [distance(p2, a, b) for a, b in sides]
    k = int(np.argmin(near))
    if knob or np.linalg.norm(p2 - centre2) < near[k]:
        return [lift(centre2)]
    a, b = sides[k]
    first, second = (a, b) if np.linalg.norm(p2 - a) <= np.linalg.norm(p2 - b) else (b, a)
    return [lift(first), lift(second)]


def _directions(count: int) -> np.ndarray:
    """``count`` unit directions spread over the sphere (a Fibonacci lattice,
    turned off the axes so that no ray runs along a box's edge or face)."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = k * math.pi * (3.0 - math.sqrt(5.0)) + 0.1234
    r = np.sqrt(1.0 - z**2)
    d = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return d @ trimesh.transformations.euler_matrix(0.11, 0.23, 0.37)[:3, :3].T


class Occupancy:
    """How deep points lie inside a mesh (open3d ``RaycastingScene``), for
    meshes that need not be closed.

    A point is inside when at least ``agree`` of ``rays`` rays from it cross
    the surface an odd number of times, and its depth is then its distance
    to the surface (0 outside). Parity along one ray, as a signed distance
    takes it, calls the space in front of an open-fronted carcass "inside"
    (the ray into the cavity crosses its back wall once); most other rays
    from there escape, so a supermajority reads it as outside.
    """

    def __init__(self, mesh: trimesh.Trimesh, rays: int = 9, agree: int = 7) -> None:
        import open3d as o3d

        self._o3c = o3d.core
        self.rays, self.agree = _directions(rays), agree
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(
            o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
            o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
        )

    def depth(self, points: np.ndarray) -> np.ndarray:
        """(N,) metres inside the mesh, 0 for a point outside."""
        points = np.asarray(points, dtype=np.float32)
        if not len(points):
            return np.zeros(0)
        R = len(self.rays)
        rays = np.concatenate(
            [np.repeat(points, R, axis=0), np.tile(self.rays, (len(points), 1))], axis=1
        ).astype(np.float32)
        hits = self.scene.count_intersections(self._o3c.Tensor(rays)).numpy().reshape(-1, R)
        inside = (hits % 2 == 1).sum(axis=1) >= self.agree
        depth = np.zeros(len(points))
        if inside.any():
            near = self.scene.compute_distance(self._o3c.Tensor(points[inside])).numpy()
            depth[inside] = near
        return depth


def _rotate(points: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    rot = trimesh.transformations.rotation_matrix(angle, axis, pivot)
    return points @ rot[:3, :3].T + rot[:3, 3]


def sweep(
    occupancy: Occupancy,
    own: cKDTree,
    points: np.ndarray,
    kind: JointType,
    axis: np.ndarray,
    pivot: np.ndarray,
    span: float,
    fractions: np.ndarray,
    tolerance: float,
    share: float = 0.1,
) -> np.ndarray:
    """Penetration depth (metres, per fraction of ``span``) of ``points`` moved
    by ``fraction * span`` about (revolute) or along (prismatic) ``axis``: the
    depth inside the object at rest that ``share`` of the moved points reach,
    counting as 0 those within ``tolerance`` of the part's own points at rest
    (``own``)."""
    moved = []
    for f in fractions:
        if kind is JointType.PRISMATIC:
            moved.append(points + f * span * axis)
        else:
            moved.append(_rotate(points, pivot, axis, f * span))
    moved = np.concatenate(moved)
    # a point still on the part's own place at rest is not cast (a wheel's spin,
    # a hinge's near edge): only the others can penetrate
    away, _ = own.query(moved, k=1, distance_upper_bound=tolerance * (1 + 1e-9))
    left = np.flatnonzero(~np.isfinite(away))
    depth = np.zeros(len(moved))
    depth[left] = occupancy.depth(moved[left])
    depth = depth.reshape(len(fractions), len(points))
    return np.quantile(depth, 1.0 - share, axis=1)


def _free(depths: np.ndarray, tolerance: float) -> int:
    """How many leading states stay within ``tolerance``."""
    bad = np.flatnonzero(depths > tolerance)
    return int(bad[0]) if len(bad) else len(depths)


def _move_pivot(obj: ArticulatedObject, joint: Joint, delta: np.ndarray) -> ArticulatedObject:
    """``obj`` with ``joint``'s frame moved by ``delta`` (object frame) and the
    child's mesh and its joints moved back, so that nothing moves at rest."""
    poses = forward_kinematics(obj)
    R_parent = poses[joint.parent][:3, :3]
    R_child = poses[joint.child][:3, :3]
    origin = joint.origin.copy()
    origin[:3, 3] += R_parent.T @ delta
    local = R_child.T @ delta
    links = []
    for link in obj.links:
        if link.name == joint.child and link.mesh is not None:
            mesh = link.mesh.copy()
            mesh.vertices = np.asarray(mesh.vertices) - local
            collision = link.collision
            if collision is not None:
                collision = tuple(
                    trimesh.Trimesh(np.asarray(c.vertices) - local, c.faces, process=False)
                    for c in collision
                )
            link = dataclasses.replace(link, mesh=mesh, collision=collision)
        links.append(link)
    joints = []
    for j in obj.joints:
        if j.name == joint.name:
            j = dataclasses.replace(j, origin=origin)
        elif j.parent == joint.child:
            o = j.origin.copy()
            o[:3, 3] -= local
            j = dataclasses.replace(j, origin=o)
        joints.append(j)
    return dataclasses.replace(obj, links=tuple(links), joints=tuple(joints))


def _set_motion(obj, joint, axis_world, limits) -> ArticulatedObject:
    R = forward_kinematics(obj)[joint.child][:3, :3]
    joints = tuple(
        dataclasses.replace(j, axis=R.T @ axis_world, limits=limits) if j.name == joint.name else j
        for j in obj.joints
    )
    return dataclasses.replace(obj, joints=joints)


def _samples(mesh: trimesh.Trimesh, count: int, seed: int) -> np.ndarray:
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(points, dtype=np.float64)


def _join(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """The meshes as one, vertices and faces stacked (``trimesh.util.concatenate``'s
    geometry without its copies of every cached and visual property); one mesh is
    itself, its cached areas and normals kept for the next joint that samples it."""
    if len(meshes) == 1:
        return meshes[0]
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    vertices = np.concatenate([np.asarray(m.vertices, dtype=np.float64) for m in meshes])
    faces = np.concatenate([np.asarray(m.faces) + o for m, o in zip(meshes, offsets, strict=True)])
    return trimesh.Trimesh(vertices, faces, process=False)


def refine(obj: ArticulatedObject, config: RefineConfig | None = None) -> ArticulatedObject:
    """``obj`` with every movable joint snapped, re-pivoted and swept (see the
    module doc); its report in ``metadata["refinement"]``. Every link keeps its
    faces and its place at rest."""
    cfg = config or RefineConfig()
    movable = [j for j in obj.ordered_joints if j.type is not JointType.FIXED]
    rest = link_meshes(obj)
    if not movable or not rest:
        return dataclasses.replace(obj, metadata={**obj.metadata, REFINEMENT_KEY: {}})
    whole = _join(list(rest.values()))
    size = float(np.ptp(whole.vertices, axis=0).max())
    tol = cfg.tolerance * size
    occupancy = Occupancy(whole) if cfg.sweep else None
    reports: dict[str, dict] = {}
    for joint in movable:
        obj, report = _refine_joint(obj, joint.name, rest, occupancy, size, tol, cfg)
        reports[joint.name] = report.as_dict()
    return dataclasses.replace(obj, metadata={**obj.metadata, REFINEMENT_KEY: reports})


def _refine_joint(obj, name, rest, occupancy, size, tol, cfg):
    joint = next(j for j in obj.joints if j.name == name)
    report = JointReport(limits_before=joint.limits, limits=joint.limits)
    moving = set(obj.subtree(joint.child))
    part_meshes = [rest[n] for n in moving if n in rest]
    base_meshes = [rest[n] for n in rest if n not in moving]
    if not part_meshes:
        report.verdict = "immobile"
        return obj, report
    part = _join(part_meshes)
    base = _join(base_meshes) if base_meshes else None
    points = _samples(part, cfg.points, cfg.seed)
    dense = _samples(part, 4 * cfg.points, cfg.seed + 1)
    pose = forward_kinematics(obj)[joint.child]
    axis = _unit(pose[:3, :3] @ joint.axis)
    pivot = pose[:3, 3].copy()

    spins = cfg.sweep and occupancy is not None and joint.type is JointType.CONTINUOUS
    if cfg.snap or spins:
        base_points = np.asarray(base.vertices) if base is not None else np.zeros((0, 3))
        directions = _dominant_directions(base_points, dense)
    if cfg.snap:
        groups = list(directions)
        if joint.type is JointType.PRISMATIC:
            normal = (part.face_normals * part.area_faces[:, None]).sum(0)
            if np.linalg.norm(normal) > 0.5 * part.area:  # a front that faces one way
                groups.append(_unit(normal)[None])
        axis, report.snap_degrees = snap_axis(axis, groups, cfg.snap_degrees)
    # the axis is a plausible one: on one of the object's dominant directions (snapped)
    # or within the snap angle of the object's own frame (a reconstruction is levelled)
    confirmed = float(np.abs(axis).max()) >= math.cos(math.radians(cfg.snap_degrees)) or (
        cfg.snap and any(float(np.abs(np.asarray(g) @ axis).max()) > 1.0 - 1e-9 for g in groups)
    )

    pivots = [pivot]
    limits = joint.limits
    two_sided = limits is not None and min(limits[1], -limits[0]) >= 0.05 * max(
        limits[1], -limits[0], 1e-12
    )
    # a hinge (a door, a lid: one-sided) sits on the part's edge; a swivel or a
    # knob (two-sided or continuous) turns through the part itself
    if cfg.pivot and joint.type.angular and not (two_sided and joint.type is JointType.REVOLUTE):
        # the hinge is on the child link's own edge, not on a handle fixed to it
        own_link = rest.get(joint.child)
        edge_points = _samples(own_link, 4 * cfg.points, cfg.seed + 2) if own_link else dense
        pivots = place_pivot(edge_points, axis, pivot, knob=joint.type is JointType.CONTINUOUS)
        pivots = [p for p in pivots if np.linalg.norm(p - pivot) <= cfg.pivot_reach * size]
        pivots = pivots or [pivot]

    chosen_axis, chosen_pivot, chosen_limits = axis, pivots[0], limits
    if cfg.sweep and occupancy is not None and joint.type.limited and limits is not None:
        swivel = None
        if two_sided and joint.type.angular and confirmed and base is not None:
            # a swivel about a plausible axis turns through its own place at rest
            # (a lamp's head, a spout, a lid's hinge edge): swept against the rest
            # of the object only
            swivel = Occupancy(base)
        chosen_axis, chosen_pivot, chosen_limits = _sweep_joint(
            swivel or occupancy, part, base, points, dense, joint.type, axis, pivots, limits,
            size, tol, cfg, report,
        )  # fmt: skip
        if not report.passes:  # reported, not silently fixed: the prediction stays
            report.limits = joint.limits
            report.snap_degrees = 0.0
            return obj, report
    elif spins:
        half = points[: len(points) // 2]  # a random half: a turn's states are alike
        chosen_axis = _spin_axis(
            occupancy, cKDTree(dense), half, axis, directions, chosen_pivot, tol, cfg, report
        )
    report.limits = None if chosen_limits is None else tuple(float(v) for v in chosen_limits)
    delta = chosen_pivot - pivot
    if joint.type.angular and float(np.linalg.norm(delta)) > 0.0:
        obj = _move_pivot(obj, joint, delta)
        report.pivot_moved = float(np.linalg.norm(delta))
        joint = next(j for j in obj.joints if j.name == name)
    obj = _set_motion(obj, joint, chosen_axis, chosen_limits)
    return obj, report


def _sweep_joint(occupancy, part, base, points, dense, kind, axis, pivots, limits, size, tol,
                 cfg, report):  # fmt: skip
    """(axis, pivot, limits) chosen by sweeping; ``report`` filled in.

    A one-sided range (a door, a drawer: the other side under 5 % of it) is
    tried in both senses, at every candidate pivot; a two-sided one (a
    swivel, a lever, a laptop lid resting open) keeps its sense and pivot,
    each side swept out from rest and cut where it starts to penetrate
    (``immobile`` when neither side can move). Between candidates that move as
    far, the one that takes the part furthest from the base's centre wins: a
    door swings out, not in, when a thin wall cannot tell, and an inset door
    hinges on its outer corner."""
    fractions = np.arange(1, cfg.steps + 1) / cfg.steps
    own = cKDTree(dense)
    centre = np.asarray(base.vertices).mean(0) if base is not None else points.mean(0)
    grain = 0.05 * size  # outward distances closer than this are a tie: the prediction wins

    def depths(sense, pivot, span):
        # a few states at a time, up to the first that penetrates: :func:`_free` reads no further
        out = []
        for chunk in np.array_split(fractions, 3):
            out.append(sweep(
                occupancy, own, points, kind, sense * axis, pivot, span, chunk, tol, cfg.share
            ))  # fmt: skip
            if (out[-1] > tol).any():
                break
        return np.concatenate(out)

    def outward(sense, pivot, span):
        if kind is JointType.PRISMATIC:
            moved = points + span * sense * axis
        else:
            moved = _rotate(points, pivot, sense * axis, span)
        return round(float(np.linalg.norm(moved - centre, axis=1).mean()) / grain)

    lo, hi = float(limits[0]), float(limits[1])
    big = max(hi, -lo, 0.0)
    if big <= 0.0:
        report.verdict = "immobile"
        return axis, pivots[0], limits
    if min(hi, -lo) < 0.05 * big:
        sense = 1.0 if hi >= -lo else -1.0
        span = big
        if kind is JointType.PRISMATIC:
            span = max(span, _drawer_travel(part, base, axis, cfg, size))
        best, order = None, 0
        for s in (sense, -sense):
            for p in pivots:
                free = _free(depths(s, p, span), tol)
                travel = span * free / cfg.steps
                key = (free, outward(s, p, travel) if free else 0, -order)
                order += 1
                if best is None or key > best[0]:
                    best = (key, s, p)
        (free, _, _), s, pivot = best
        if free == 0:
            report.verdict = "immobile"
            return axis, pivots[0], limits
        report.reversed = bool(s != sense)
        travel = span * free / cfg.steps
        axis, new_limits, travels = s * axis, (0.0, travel), [(1.0, travel)]
        report.verdict = "ok" if free == cfg.steps else "cut"
    else:  # a swivel, a lid resting half open: each side swept out from rest, cut on its own
        pivot = pivots[0]
        frees = [
            _free(depths(sense, pivot, side), tol) if side > 0.0 else cfg.steps
            for sense, side in ((1.0, hi), (-1.0, -lo))
        ]
        if max(frees) == 0:
            report.verdict = "immobile"
            return axis, pivot, limits
        new_limits = (lo * frees[1] / cfg.steps, hi * frees[0] / cfg.steps)
        travels = [(1.0, new_limits[1]), (-1.0, -new_limits[0])]
        report.verdict = "ok" if min(frees) == cfg.steps else "cut"
    worst = np.zeros(3)
    for sense, travel in travels:
        if travel > 0:
            final = sweep(
                occupancy, own, points, kind, sense * axis, pivot, travel,
                np.array([0.25, 0.5, 1.0]), tol, cfg.share,
            )  # fmt: skip
            worst = np.maximum(worst, final)
    report.penetration = {
        k: float(d / size) for k, d in zip(("25", "50", "100"), worst, strict=True)
    }
    if float(worst.max()) > tol:
        report.verdict = "fails"
    return axis, pivot, new_limits


SPIN_STATES = 6
"""A continuous joint is spun through the sixths of a turn (a wheel's or a
knob's part is round about its axis: more states find nothing new)."""


def _spin_axis(occupancy, own, points, axis, groups, pivot, tol, cfg, report):
    """The axis a continuous joint (a wheel, a knob) spins about: ``axis`` when a
    full turn about it keeps the part out of the object, else the first
    candidate (``groups`` in order, :func:`_dominant_directions`; in a group the
    nearest ``axis`` first) that the part is round about (a turn keeps all but
    ``cfg.share`` of its points on its own surface at rest: a wheel's axle) and
    that keeps it out, else ``axis``, reported as failing.
    Its penetration is the deepest over the first 25 / 50 / 100 % of the turn."""
    fractions = np.arange(1, SPIN_STATES) / SPIN_STATES
    size = tol / cfg.tolerance

    def spin(direction):
        # a third of the turn at a time, up to the first that penetrates
        out = np.full(len(fractions), np.inf)
        for chunk in np.array_split(np.arange(len(fractions)), 2):
            out[chunk] = sweep(occupancy, own, points, JointType.REVOLUTE, direction, pivot,
                               2.0 * math.pi, fractions[chunk], tol, cfg.share)  # fmt: skip
            if (out[chunk] > tol).any():
                break
        return out

    def penetration(depths):
        seen = np.where(np.isfinite(depths), depths, 0.0)
        return {
            key: float(seen[fractions <= share + 1e-9].max(initial=0.0) / size)
            for key, share in (("25", 0.25), ("50", 0.5), ("100", 1.0))
        }

    def round_about(direction):
        # turned about its axle, a wheel stays on its own surface (a k-d tree query, no rays)
        for f in fractions:
            away, _ = own.query(
                _rotate(points, pivot, direction, 2.0 * math.pi * f), k=1,
                distance_upper_bound=tol * (1 + 1e-9),
            )  # fmt: skip
            if float(np.mean(~np.isfinite(away))) > cfg.share:
                return False
        return True

    first = spin(axis)
    report.penetration = penetration(first)
    if float(first.max()) <= tol:
        return axis
    ranked = [
        candidate
        for group in groups
        for candidate in sorted(np.asarray(group), key=lambda d: -abs(float(d @ axis)))
    ]
    tried = [axis]
    for candidate in ranked:
        c = _unit(np.asarray(candidate, dtype=np.float64))
        c = c * (np.sign(float(c @ axis)) or 1.0)
        if max(abs(float(c @ t)) for t in tried) > math.cos(math.radians(2.0)):
            continue  # the axis itself, or a direction already spun
        tried.append(c)
        if not round_about(c):
            continue
        spun = spin(c)
        if float(spun.max()) <= tol:
            report.snap_degrees += math.degrees(math.acos(min(1.0, float(c @ axis))))
            report.penetration = penetration(spun)
            return c
    report.verdict = "fails"
    return axis


def _drawer_travel(part, base, axis, cfg: RefineConfig, size: float) -> float:
    """A drawer's travel: its own depth along ``axis``, capped at
    ``cfg.drawer_share`` of the object's depth there; 0 (keep the predicted
    travel) when the part is only a front, whose box the mesh does not show."""
    own = float(np.ptp(np.asarray(part.vertices) @ axis))
    if own < cfg.tolerance * size * 3:
        return 0.0
    if base is None:
        return own
    depth = float(np.ptp(np.asarray(base.vertices) @ axis))
    return min(own, cfg.drawer_share * depth)
