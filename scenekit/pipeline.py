"""Build one scene: load → reconstruct → place → export.

:func:`build_scene` reads like its job::

    scene = load_scene(path)                          # checked before any work
    meshes = load every object's mesh                 # bad input stops here
    into a staging folder:
        for each object, on every core (BuildOptions.workers threads; scenekit.parallel):
            reconstruct (or keep rigid) → collision shapes → place at its pose
            → its URDF, MJCF and parts under objects/<id>/
        export scene.usda (and each object's USD asset), report.json
    publish it to ``out``                             # whole or not at all

Output (``out/``)::

    scene.usda                  a ground plane, a physics scene, every object referenced
                                from its asset and placed at its pose (docs/usd.md)
    objects/<id>/<id>.usda      the object alone, its own articulation (an Isaac Lab asset)
    objects/<id>/urdf/<id>.urdf the object in its own frame (scale baked), meshes/ beside
    objects/<id>/mjcf/<id>.xml  the object at its pose, meshes/ beside
    objects/<id>/parts/<link>.obj  each part's mesh in the world frame, at rest
    report.json                 per object: status, parts, world-frame joints (each with
                                its refinement report), timings, warnings; every file
                                the build wrote (``files``)

``out`` must be new, empty or an earlier build; only scenekit's own files in
it are ever replaced (:mod:`scenekit.output`).

An object whose reconstruction fails is exported as one rigid body with
``status = "failed"`` and the reason in its report; :class:`BuildReport.ok` is
then False (the CLI exits 4 unless ``--allow-partial``). Bad input (a missing
mesh, an invalid pose) raises :class:`~assetio.errors.SceneError` before
anything is written.
"""

from __future__ import annotations

import copy
import json
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import trimesh

from assetio import ArticulatedObject, JointType, Link, Placed, place
from assetio.collision import CollisionConfig, with_collision
from assetio.scene import Scene, SceneObject, load_object_mesh, load_scene
from assetio.transforms import quat_wxyz
from objectrec.protocol import Reconstructor

from .output import GENERATOR, MANIFEST, check_output, staged_output
from .reconstructors import get_reconstructor

__all__ = [
    "BUILD_COLLISION",
    "FORMATS",
    "BuildOptions",
    "BuildReport",
    "ObjectReport",
    "build_scene",
]

log = logging.getLogger(__name__)

FORMATS = ("usd", "urdf", "mjcf")

BUILD_COLLISION = CollisionConfig()
"""A build's collision shapes: V-HACD per part (docs/collision.md), bounded by sizes, not time."""

#: ``progress(object_id, stage)`` is called as each object enters a stage.
Progress = Callable[[str, str], None]

STAGES = ("reconstruct", "collision", "place", "export")
"""An object's stages, in order, as :data:`Progress` names them."""


def _silent(_object_id: str, _stage: str) -> None:
    """A :data:`Progress` that reports nothing."""


@dataclass(frozen=True)
class BuildOptions:
    """Choices for :func:`build_scene`.

    Attributes:
        formats: any of ``"usd"`` (the scene stage), ``"urdf"``, ``"mjcf"``.
        collision: how collision shapes are made: :data:`BUILD_COLLISION`
            (a convex decomposition of each part), or
            ``CollisionConfig(method="hull")`` (one convex hull per part).
        reconstructor: a registered name (``objectrec eval --help`` lists
            them) or ``"auto"``: the shipped network when it is installed,
            else ``rigid``. Ignored when :func:`build_scene` gets an instance.
        device: ``"cpu"`` or ``"cuda"``, for reconstructors that take one
            (``"cuda"`` without CUDA raises ``DeviceUnavailable``, never falls
            back to the CPU).
        reconstructor_options: the reconstructor's own keyword options, e.g.
            ``{"confidence": 0.4}`` (``scenekit build -O confidence=0.4``).
        previews: render ``previews/<id>.png`` (each object at six states; see
            :mod:`scenekit.render`) and link them in the report. Needs ``urdf``.
        workers: threads that build the scene's objects at once (reconstruct
            and collision shapes), this one among them, all with the one
            reconstructor (:mod:`scenekit.parallel`); None: one per core
            (``os.cpu_count()``), 1: all in this thread. Every object's network
            runs on one torch thread whatever the count, so the files are the
            same byte for byte for any ``workers`` (torch's intra-op threads
            change its results' last bits and gain little on its small layers).
    """

    formats: tuple[str, ...] = FORMATS
    collision: CollisionConfig = BUILD_COLLISION
    reconstructor: str = "auto"
    device: str = "cpu"
    reconstructor_options: Mapping[str, Any] = field(default_factory=dict)
    previews: bool = False
    workers: int | None = None

    def __post_init__(self) -> None:
        if self.workers is not None and (
            isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1
        ):
            raise ValueError(f"workers must be a whole number >= 1, got {self.workers!r}")
        unknown = sorted(set(self.formats) - set(FORMATS))
        if unknown or not self.formats:
            raise ValueError(f"formats: {unknown or 'none'} (choose from {', '.join(FORMATS)})")
        if self.previews and "urdf" not in self.formats:
            raise ValueError("previews are rendered from the URDFs: add urdf to formats")
        if self.device not in ("cpu", "cuda"):
            raise ValueError(f"device must be 'cpu' or 'cuda', got {self.device!r}")


@dataclass
class ObjectReport:
    """What became of one object (``report.json``'s ``objects[k]``)."""

    id: str
    status: str  # "articulated" | "rigid" | "failed"
    category: str | None
    pose: dict[str, Any] = field(default_factory=dict)  # rigid: rotation wxyz, translation
    source_mesh: str | None = None  # the scene's input mesh (absolute path)
    preview: str | None = None  # out-relative path of the contact sheet, with --previews
    parts: list[dict[str, Any]] = field(default_factory=list)
    joints: list[dict[str, Any]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    error: str | None = None


@dataclass
class BuildReport:
    """The whole build (``report.json``)."""

    scene: str
    out: str
    reconstructor: str
    objects: list[ObjectReport]
    seconds: float
    files: list[str]  # every file the build wrote (out-relative), report.json aside

    @property
    def ok(self) -> bool:
        """True when no object failed."""
        return not self.failed

    @property
    def failed(self) -> list[str]:
        return [o.id for o in self.objects if o.status == "failed"]

    def to_json(self) -> dict[str, Any]:
        return {"generator": GENERATOR, **asdict(self), "ok": self.ok}


def build_scene(
    scene: Scene | str | os.PathLike,
    out: str | os.PathLike,
    *,
    reconstructor: Reconstructor | None = None,
    options: BuildOptions | None = None,
    progress: Progress | None = None,
    force: bool = False,
) -> BuildReport:
    """Build ``scene`` (a ``scene.json`` path or a loaded :class:`Scene`) into ``out``.

    ``out`` must be new, empty or a previous build, else :class:`OutputError`
    is raised before any work; ``force`` writes into any folder. Only the files
    of a previous build and of this one are replaced (see :mod:`scenekit.output`).
    """
    start = time.perf_counter()
    options = options or BuildOptions()
    progress = progress or _silent
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    out = Path(out)
    check_output(out, scene_dir=scene.root, force=force)
    if reconstructor is None and all(obj.articulated is False for obj in scene.objects):
        reconstructor = get_reconstructor("rigid")  # nothing to reconstruct: no network to load
    reconstructor = reconstructor or get_reconstructor(
        options.reconstructor, options.device, options.reconstructor_options
    )
    meshes = {obj.id: load_object_mesh(scene, k) for k, obj in enumerate(scene.objects)}

    with staged_output(out, scene_dir=scene.root, force=force) as staging:
        # each object's own files are written as it is built; the scene's stage once all are
        built = _build_objects(scene, meshes, reconstructor, options, progress, staging)
        placed = [p for p, _ in built]
        reports = [r for _, r in built]
        _export_scene(staging, placed, reports, options)
        if options.previews:
            _previews(staging, placed, reports)
        files = sorted(str(p.relative_to(staging)) for p in staging.rglob("*") if p.is_file())
        report = BuildReport(
            scene=scene.name,
            out=str(out),
            reconstructor=reconstructor.name,
            objects=reports,
            seconds=time.perf_counter() - start,
            files=files,
        )
        (staging / MANIFEST).write_text(json.dumps(report.to_json(), indent=2) + "\n")
    return report


def _previews(folder: Path, placed: list[Placed], reports: list[ObjectReport]) -> None:
    """``previews/<id>.png`` per object, rendered from the objects in memory."""
    from .render import preview_sheet

    (folder / "previews").mkdir()
    for p, report in zip(placed, reports, strict=True):
        path = folder / "previews" / f"{p.id}.png"
        preview_sheet(p.object, p.id).save(path)
        report.preview = str(path.relative_to(folder))


def _build_objects(
    scene: Scene,
    meshes: dict[str, trimesh.Trimesh],
    reconstructor: Reconstructor,
    options: BuildOptions,
    progress: Progress,
    stage: Path,
) -> list[tuple[Placed, ObjectReport]]:
    """Every object of ``scene`` built and its files written under ``stage``, in
    order, by this thread and
    ``options.workers - 1`` more (:func:`scenekit.parallel.run_all`), all with
    the one ``reconstructor``. What an object's build warns about is logged
    here, as it comes back."""
    from .parallel import run_all

    items = [(obj, meshes[obj.id], scene.path(obj.mesh), options) for obj in scene.objects]
    caller = threading.get_ident()
    reported: set[str] = set()  # built on the caller's thread: its stages reported as they came

    def build(item: tuple) -> tuple[Placed, ObjectReport]:
        # the caller's progress is called from the caller's thread only
        if threading.get_ident() != caller:
            return _build_object(*item[:3], reconstructor, item[3], _silent, stage)
        reported.add(item[0].id)
        return _build_object(*item[:3], reconstructor, item[3], progress, stage)

    def done(_k: int, result: tuple[Placed, ObjectReport]) -> None:
        placed, report = result
        if placed.id not in reported:  # built by another thread: its stages reported now
            for name in STAGES:
                progress(placed.id, name)
        if report.status == "failed":
            log.warning("%s: reconstruction failed (%s): exported as one rigid body",
                        placed.id, report.error)  # fmt: skip
        for warning in report.warnings:
            log.warning("%s: %s", placed.id, warning)

    threads = min(options.workers or os.cpu_count() or 1, len(items))
    with _one_thread():
        return run_all(items, build, threads, done)


@contextmanager
def _one_thread() -> Iterator[None]:
    """torch and numpy's BLAS on one thread each while objects are built here
    (see ``BuildOptions.workers`` and :func:`objectrec.workers.blas_threads`)."""
    import sys

    from objectrec.workers import blas_threads

    torch = sys.modules.get("torch")  # not imported: nothing of ours runs on it
    before = torch.get_num_threads() if torch is not None else None
    if torch is not None:
        torch.set_num_threads(1)
    try:
        with blas_threads(1):
            yield
    finally:
        if torch is not None:
            torch.set_num_threads(before)


def _rigid(obj: SceneObject, mesh: trimesh.Trimesh) -> ArticulatedObject:
    return ArticulatedObject(
        name=obj.id, links=(Link("base", mesh=mesh, label="body"),), category=obj.category
    )


def _build_object(
    obj: SceneObject,
    mesh: trimesh.Trimesh,
    source: Path,
    reconstructor: Reconstructor,
    options: BuildOptions,
    progress: Progress,
    stage: Path,
) -> tuple[Placed, ObjectReport]:
    """One object reconstructed, given collision shapes, placed and its own
    files written under ``stage`` (:func:`_export_object`)."""
    timings: dict[str, float] = {}

    progress(obj.id, "reconstruct")
    with _timed(timings, "reconstruct"):
        result, outcome = _reconstruct(obj, mesh, reconstructor)
        result = _with_density(result, obj.physics.density)

    progress(obj.id, "collision")
    with _timed(timings, "collision"):
        result = with_collision(result, options.collision)

    progress(obj.id, "place")
    placed = place(result, obj.pose.to_pose(), id=obj.id, fixed_base=obj.physics.fixed_base)
    parts, joints = _describe(placed)
    pose = {
        "rotation": quat_wxyz(placed.transform[:3, :3]).tolist(),
        "translation": placed.transform[:3, 3].tolist(),
        "scale": obj.pose.scale,  # baked into every exported part; the input mesh's scale
    }
    report = ObjectReport(
        id=obj.id, category=obj.category, pose=pose, source_mesh=str(source), parts=parts,
        joints=joints, timings=timings, **outcome,
    )  # fmt: skip

    progress(obj.id, "export")
    with _timed(timings, "export"):
        _export_object(stage, placed, options)
    return placed, report


@contextmanager
def _timed(timings: dict[str, float], stage: str) -> Iterator[None]:
    t = time.perf_counter()
    yield
    timings[stage] = time.perf_counter() - t


def _reconstruct(
    obj: SceneObject, mesh: trimesh.Trimesh, reconstructor: Reconstructor
) -> tuple[ArticulatedObject, dict[str, Any]]:
    """The object jointed (or rigid, as asked or on failure) and its report's
    ``status``, ``error`` and ``warnings``."""
    if obj.articulated is False:
        return _rigid(obj, mesh), {"status": "rigid"}
    try:
        result = reconstructor.reconstruct(mesh, category=obj.category)
    except Exception as e:  # any reconstructor failure leaves the object rigid, reported
        return _rigid(obj, mesh), {"status": "failed", "error": f"{type(e).__name__}: {e}"}
    result = replace(result, name=obj.id, category=result.category or obj.category)
    if result.movable_joints:
        return result, {"status": "articulated", "warnings": _refinement_warnings(result)}
    warnings = ["no confident movable part found: exported as rigid"] if obj.articulated else []
    return result, {"status": "rigid", "warnings": warnings}


def _refinement_warnings(obj: ArticulatedObject) -> list[str]:
    """One warning per joint that :func:`objectrec.refine.refine` found still not
    physically possible (verdict ``fails`` or ``immobile``)."""
    warnings = []
    for name, joint in _refinement(obj).items():
        deepest = max(joint.get("penetration", {}).values(), default=0.0)
        if joint.get("verdict") == "fails":
            warnings.append(
                f"joint {name}: not physically possible (refinement verdict 'fails': the part "
                f"penetrates the object by up to {deepest:.1%} of its longest side)"
            )
        elif joint.get("verdict") == "immobile":
            warnings.append(
                f"joint {name}: not physically possible (refinement verdict 'immobile': the "
                "part cannot move either way without penetrating the object)"
            )
    return warnings


def _refinement(obj: ArticulatedObject) -> dict[str, dict[str, Any]]:
    """``{joint name: report}`` from ``metadata["refinement"]``, a copy; ``{}`` when the
    reconstructor did not refine. The names are the object's own, kept as they are
    through placement and into every written file."""
    return copy.deepcopy(dict(obj.metadata.get("refinement", {})))


def _with_density(obj: ArticulatedObject, density: float | None) -> ArticulatedObject:
    """``obj`` with every link at ``density`` (kg/m^3), when the scene gives one."""
    if density is None:
        return obj
    links = tuple(replace(link, density=density, inertial=None) for link in obj.links)
    return replace(obj, links=links)


def _describe(placed: Placed) -> tuple[list[dict], list[dict]]:
    """Parts and joints of ``placed`` in the world frame, at rest.

    A joint's ``refinement`` is what :func:`objectrec.refine.refine` reported
    for it (None when it was not refined), as reported: its lengths
    (``pivot_moved``, a prismatic joint's ``limits``) are in the reconstructed
    mesh's own units, before the scene's scale; the joint's ``limits`` are the
    exported ones.
    """
    obj = placed.object
    world = placed.link_world_poses()
    confidence = dict(obj.metadata.get("confidence", {}))
    refinement = _refinement(obj)
    parts = [
        {
            "name": link.name,
            "label": link.label,
            "mass_kg": obj.inertials[link.name].mass if link.mesh is not None else 0.0,
            "faces": 0 if link.mesh is None else len(link.mesh.faces),
            "collision_pieces": len(link.collision or ()),
            "confidence": confidence.get(link.name),
        }
        for link in obj.links
    ]
    joints = []
    for joint in obj.joints:
        frame = world[joint.parent] @ joint.origin
        entry = {
            "name": joint.name,
            "type": str(joint.type),
            "parent": joint.parent,
            "child": joint.child,
            "axis": (frame[:3, :3] @ joint.axis).tolist(),
            "pivot": frame[:3, 3].tolist(),
            "limits": None if joint.limits is None else list(joint.limits),
            "units": "m" if joint.type == JointType.PRISMATIC else "rad",
            "refinement": refinement.get(joint.name),
        }
        joints.append(entry)
    return parts, joints


def _export_object(stage: Path, p: Placed, options: BuildOptions) -> None:
    """``objects/<id>/``'s URDF, MJCF and world-frame parts written under ``stage``
    (its USD asset comes with the scene's stage, :func:`_export_scene`)."""
    from assetio import write_mjcf, write_urdf

    folder = stage / "objects" / p.id
    if "urdf" in options.formats:
        write_urdf(p.object, folder / "urdf" / f"{p.id}.urdf")
    if "mjcf" in options.formats:
        write_mjcf(p, folder / "mjcf" / f"{p.id}.xml")
    world = p.link_world_poses()
    for link in p.object.links:
        if link.mesh is not None:
            path = folder / "parts" / f"{link.name}.obj"
            path.parent.mkdir(parents=True, exist_ok=True)
            link.mesh.copy().apply_transform(world[link.name]).export(path)


def _export_scene(
    stage: Path, placed: list[Placed], reports: list[ObjectReport], options: BuildOptions
) -> None:
    """``scene.usda`` and every object's USD asset written under ``stage``."""
    from assetio import write_usd

    if "usd" in options.formats:
        t = time.perf_counter()
        write_usd(placed, stage / "scene.usda")
        for report in reports:  # one stage for all objects: its time is shared
            report.timings["export"] += (time.perf_counter() - t) / len(reports)
