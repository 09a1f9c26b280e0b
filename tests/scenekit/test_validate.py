"""scenekit validate: a verdict per object from validators, the physics parser and Newton."""

from __future__ import annotations

import pytest

from assetio import examples
from assetio.collision import CollisionConfig
from scenekit import BuildOptions, build_scene
from scenekit.cli import EXIT_INVALID, EXIT_OK, main
from scenekit.motion import DRIVE_TOLERANCE, REST_TOLERANCE
from scenekit.validate import validate_stage

from .conftest import LookupReconstructor

pytestmark = pytest.mark.sim
O = "/World/Objects"


@pytest.fixture(scope="module")
def stage(tmp_path_factory):
    pytest.importorskip("newton")
    pytest.importorskip("mujoco")
    from .conftest import write_scene

    root = tmp_path_factory.mktemp("validate")
    options = BuildOptions(collision=CollisionConfig(method="hull"), formats=("usd", "mjcf"))
    build_scene(write_scene(root / "scene"), root / "out", reconstructor=LookupReconstructor(),
                options=options)  # fmt: skip
    return root / "out" / "scene.usda"


@pytest.fixture(scope="module")
def verdicts(stage):
    return {v.id: v for v in validate_stage(stage)}


def test_every_object_passes_in_newton_and_mujoco(verdicts):
    assert set(verdicts) == {"cab", "lap", "door"}
    for v in verdicts.values():
        assert v.ok, (v.id, v.checks, v.notes)
    assert set(verdicts["cab"].checks) == {"usd", "physics", "newton", "mujoco"}
    assert verdicts["door"].joints == {}  # rigid: nothing to drive


def test_every_limited_joint_is_driven_to_60_percent_of_its_range(verdicts):
    """Both doors and both drawers of the cabinet, each within 2 deg / 5 mm in
    both simulators, and each still within 1 deg / 2 mm with drives off."""
    cab = examples.cabinet()
    checks = {j.name: j for j in verdicts["cab"].joints.values()}
    assert set(checks) == {j.name for j in cab.movable_joints}
    for name, check in checks.items():
        lo, hi = cab.joint(name).limits
        if not check.angular:  # the cabinet is built at scale 1.2: prismatic limits stretch
            lo, hi = 1.2 * lo, 1.2 * hi
        assert check.target == pytest.approx(lo + 0.6 * (hi - lo))
        k = 0 if check.angular else 1
        for sim in ("newton", "mujoco"):
            assert abs(check.reached[sim] - check.target) <= DRIVE_TOLERANCE[k], (name, sim)
            assert check.moved[sim] <= REST_TOLERANCE[k], (name, sim)


def _copy(stage, folder):
    """The build folder of ``stage`` copied into ``folder`` (MJCF included)."""
    import shutil

    out = folder / "copy"
    shutil.copytree(stage.parent, out)
    return out / "scene.usda"


def test_a_joint_that_cannot_reach_its_target_is_named(stage, tmp_path):
    """The left door's drive made 100 times weaker: Newton leaves it short, and
    the note names the joint and its figures; the other objects pass."""
    from pxr import Usd, UsdPhysics

    path = _copy(stage, tmp_path)
    s = Usd.Stage.Open(str(path))
    drive = UsdPhysics.DriveAPI(s.GetPrimAtPath(f"{O}/cab/joints/door_left_hinge"), "angular")
    drive.GetStiffnessAttr().Set(drive.GetStiffnessAttr().Get() / 100)
    s.GetRootLayer().Save()
    verdicts = {v.id: v for v in validate_stage(path)}
    cab = verdicts["cab"]
    assert cab.checks["newton"] is False and cab.checks["mujoco"] is True
    (note,) = [n for n in cab.notes if n.startswith("newton:")]
    assert note.startswith("newton: door_left_hinge: driven to ") and "at most 2)" in note, note
    assert verdicts["lap"].ok and verdicts["door"].ok


@pytest.fixture(scope="module")
def upside_down(tmp_path_factory):
    """A fixed-base laptop upside down (half a turn about Y): its closed lid hangs from its
    hinge at rest (the friction written for this placement holds it)."""
    from .conftest import write_scene

    root = tmp_path_factory.mktemp("upside_down")
    pose = {"rotation": [0.0, 0.0, 1.0, 0.0], "translation": [0.0, 0.0, 0.5]}
    scene = write_scene(root / "scene", [{"id": "lap", "mesh": "laptop.obj", "pose": pose}])
    options = BuildOptions(collision=CollisionConfig(method="hull"), formats=("usd", "mjcf"))
    build_scene(scene, root / "out", reconstructor=LookupReconstructor(), options=options)
    return root / "out" / "scene.usda"


def test_a_lid_without_friction_sags_under_gravity(upside_down, tmp_path):
    """The hanging lid holds in both simulators; with its friction removed, in the
    USD and in the MJCF, it falls with drives off, and both say so by its name."""
    from pxr import Usd

    (held,) = validate_stage(upside_down)
    assert held.ok, held.notes
    path = _copy(upside_down, tmp_path)
    s = Usd.Stage.Open(str(path))
    s.GetPrimAtPath(f"{O}/lap/joints/lid_hinge").GetAttribute("newton:friction").Set(0.0)
    s.GetRootLayer().Save()
    mjcf = path.parent / "objects" / "lap" / "mjcf" / "lap.xml"
    text = mjcf.read_text()
    assert text.count('frictionloss="') == 1
    start = text.index('frictionloss="')
    mjcf.write_text(text[:start] + 'frictionloss="0.0"' + text[text.index('"', start + 14) + 1 :])
    (lap,) = validate_stage(path)
    assert lap.checks["newton"] is False and lap.checks["mujoco"] is False, lap.notes
    for sim in ("newton", "mujoco"):
        assert any(
            n.startswith(f"{sim}: lid_hinge: moved ") and "under gravity with drives off" in n
            for n in lap.notes
        ), lap.notes


def test_without_mjcf_mujoco_is_left_out_and_said(stage, tmp_path):
    path = _corrupt(stage, tmp_path, lambda s: None)
    cab = {v.id: v for v in validate_stage(path)}["cab"]
    assert "mujoco" not in cab.checks and cab.ok
    assert "mujoco: not run (no objects/cab/mjcf/cab.xml)" in cab.notes


def test_a_broken_joint_fails_its_object_only(stage, tmp_path, capsys):
    from pxr import Sdf, Usd, UsdPhysics

    broken = tmp_path / "broken.usda"
    s = Usd.Stage.Open(str(stage))
    s.Flatten().Export(str(broken))  # self-contained: no assets beside it
    s = Usd.Stage.Open(str(broken))
    joint = UsdPhysics.Joint(s.GetPrimAtPath("/World/Objects/lap/joints/lid_hinge"))
    joint.GetBody1Rel().SetTargets([Sdf.Path("/World/Objects/lap/nowhere")])
    s.GetRootLayer().Save()
    verdicts = {v.id: v for v in validate_stage(broken)}
    assert not verdicts["lap"].ok and not verdicts["lap"].checks["physics"]
    assert verdicts["cab"].checks["physics"] and verdicts["door"].checks["physics"]
    assert main(["validate", str(broken)]) == EXIT_INVALID
    assert main(["validate", str(stage)]) == EXIT_OK
    assert main(["validate", str(tmp_path / "missing.usda")]) != EXIT_OK


def test_a_build_folder_and_bad_paths(stage, tmp_path, capsys):
    from scenekit.cli import EXIT_INPUT

    assert main(["validate", str(stage.parent)]) == EXIT_OK
    assert main(["validate", str(tmp_path)]) == EXIT_INPUT
    assert "a folder without scene.usda" in capsys.readouterr().err
    (tmp_path / "notes.txt").write_text("not a stage")
    assert main(["validate", str(tmp_path / "notes.txt")]) == EXIT_INPUT
    assert "cannot open as a USD stage" in capsys.readouterr().err
    assert main(["validate", str(tmp_path / "missing.usda")]) == EXIT_INPUT
    assert "no such file" in capsys.readouterr().err


# -- what the simulators reject, one corruption of the built stage each ---------------------------


def _corrupt(stage, folder, edit):
    from pxr import Usd

    copy = folder / "corrupt.usda"
    s = Usd.Stage.Open(str(stage))  # held: the layer handle is weak
    s.Flatten().Export(str(copy))  # self-contained: no assets beside it
    s = Usd.Stage.Open(str(copy))
    edit(s)
    s.GetRootLayer().Save()
    return copy


def _mass(body, value):
    def edit(s):
        from pxr import UsdPhysics

        UsdPhysics.MassAPI(s.GetPrimAtPath(f"{O}/{body}")).GetMassAttr().Set(value)

    return edit


def _inertia(body, value):
    def edit(s):
        from pxr import Gf, UsdPhysics

        api = UsdPhysics.MassAPI(s.GetPrimAtPath(f"{O}/{body}"))
        api.GetDiagonalInertiaAttr().Set(Gf.Vec3f(*value))

    return edit


def _axis_w(s):
    s.GetPrimAtPath(f"{O}/lap/joints/lid_hinge").GetAttribute("physics:axis").Set("W")


def _body(end, targets):
    def edit(s):
        from pxr import Sdf, UsdPhysics

        joint = UsdPhysics.Joint(s.GetPrimAtPath(f"{O}/lap/joints/lid_hinge"))
        rel = joint.GetBody0Rel() if end == 0 else joint.GetBody1Rel()
        rel.SetTargets([Sdf.Path(t) for t in targets])

    return edit


def _no_weld(s):
    s.RemovePrim(f"{O}/door/joints/root")


def _no_weld_unmarked(s):
    # a stage written before objects carried scenekit:fixedBase
    s.GetPrimAtPath(f"{O}/door").RemoveProperty("scenekit:fixedBase")
    s.RemovePrim(f"{O}/door/joints/root")


def _no_weld_marked(s):
    # the builder marks every fixed-base object, so a cabinet with joints is caught too
    assert s.GetPrimAtPath(f"{O}/cab").GetAttribute("scenekit:fixedBase").Get() is True
    s.RemovePrim(f"{O}/cab/joints/root")


def _hull_of(n):
    def edit(s):
        import numpy as np
        from pxr import UsdGeom, Vt

        points = np.random.default_rng(0).normal(size=(n, 3))
        points *= 0.3 / np.linalg.norm(points, axis=1, keepdims=True)
        mesh = UsdGeom.Mesh(s.GetPrimAtPath(f"{O}/door/base/collision_0"))
        mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))

    return edit


def _face_index_minus_one(s):
    from pxr import UsdGeom

    mesh = UsdGeom.Mesh(s.GetPrimAtPath(f"{O}/door/base/collision_0"))
    indices = list(mesh.GetFaceVertexIndicesAttr().Get())
    mesh.GetFaceVertexIndicesAttr().Set([-1, *indices[1:]])


nan, inf = float("nan"), float("inf")
POSITIVE = "(must be finite and positive)"
LID = "joints/lid_hinge"
CORRUPTIONS = {  # name: (edit, object, note)
    "error_mass_nan": (_mass("cab/body", nan), "cab", f"body: mass nan kg {POSITIVE}"),
    "error_mass_inf": (_mass("cab/body", inf), "cab", f"body: mass inf kg {POSITIVE}"),
    "error_mass_zero": (_mass("lap/lid", 0.0), "lap", f"lid: mass 0.0 kg {POSITIVE}"),
    "error_inertia_nan": (
        _inertia("cab/door_left", (nan, 1, 1)),
        "cab",
        f"door_left: diagonal inertia (nan, 1.0, 1.0) {POSITIVE}",
    ),
    "error_inertia_negative": (
        _inertia("lap/base", (1, -1, 1)),
        "lap",
        f"base: diagonal inertia (1.0, -1.0, 1.0) {POSITIVE}",
    ),
    "error_axis_w": (_axis_w, "lap", f"{LID}: axis 'W' (must be X, Y or Z)"),
    "error_body1_dangling": (
        _body(1, [f"{O}/lap/nowhere"]),
        "lap",
        f"{LID}: body1 <{O}/lap/nowhere> names no prim",
    ),
    "error_body0_dangling": (
        _body(0, [f"{O}/lap/nowhere"]),
        "lap",
        f"{LID}: body0 <{O}/lap/nowhere> names no prim",
    ),
    "error_body1_missing": (_body(1, []), "lap", f"{LID}: body1 names no body"),
    "error_body1_not_a_body": (
        _body(1, [f"{O}/lap/joints"]),
        "lap",
        f"{LID}: body1 <{O}/lap/joints> is not a rigid body of this object",
    ),
    "error_bodies_the_same": (
        _body(0, [f"{O}/lap/lid"]),
        "lap",
        f"{LID}: body0 and body1 are the same body",
    ),
    "error_weld_deleted": (
        _no_weld,
        "door",
        "joints/root: no weld to the world, yet scenekit:fixedBase is true",
    ),
    "error_weld_deleted_unmarked": (
        _no_weld_unmarked,
        "door",
        "joints/root: no weld to the world, yet an articulation root without movable joints"
        " is fixed-base",
    ),
    "error_weld_deleted_marked": (
        _no_weld_marked,
        "cab",
        "joints/root: no weld to the world, yet scenekit:fixedBase is true",
    ),
    "error_hull_256_points": (
        _hull_of(256),
        "door",
        "base/collision_0: 256 points in a convex piece (at most 255)",
    ),
    "error_face_index_minus_one": (
        _face_index_minus_one,
        "door",
        "base/collision_0: face vertex index -1 outside its 12 points",
    ),
}


@pytest.mark.parametrize("case", sorted(CORRUPTIONS))
def test_what_simulators_reject_fails_its_object_only(stage, tmp_path, case):
    """Read from the stage before Newton: the object fails ``physics`` with a
    located reason and is left out of the simulation; the others still pass."""
    edit, bad, note = CORRUPTIONS[case]
    path = _corrupt(stage, tmp_path, edit)
    verdict = validate_stage(path)
    objects = {v.id: v for v in verdict}
    assert note in objects[bad].notes, objects[bad].notes
    assert objects[bad].checks["physics"] is False and objects[bad].checks["newton"] is None
    for v in objects.values():
        assert v.id == bad or v.ok, (v.id, v.checks, v.notes)
    assert verdict.problems == [] and not verdict.ok
    assert main(["validate", str(path)]) == EXIT_INVALID


def test_a_hull_of_255_points_passes(stage, tmp_path):
    verdict = validate_stage(_corrupt(stage, tmp_path, _hull_of(255)))
    assert verdict.ok, [(v.id, v.notes) for v in verdict]


def test_an_empty_stage_exits_5(stage, tmp_path, capsys):
    def empty(s):
        for prim in s.GetPrimAtPath(O).GetChildren():
            s.RemovePrim(prim.GetPath())

    path = _corrupt(stage, tmp_path, empty)
    verdict = validate_stage(path)
    assert verdict.objects == [] and not verdict.ok
    assert verdict.problems == [f"no objects under {O} (an empty stage)"]
    assert main(["validate", str(path)]) == EXIT_INVALID
    assert f"{path}: no objects under {O} (an empty stage)" in capsys.readouterr().err


def test_a_stage_newton_cannot_load_is_one_failure(stage, tmp_path, capsys):
    """A loop of joints in the laptop (which Newton refuses): one failure of
    the stage, no object failed, none passed."""

    def loop(s):
        from pxr import Sdf, UsdPhysics

        extra = UsdPhysics.RevoluteJoint.Define(s, f"{O}/lap/joints/extra")
        extra.CreateBody0Rel().SetTargets([Sdf.Path(f"{O}/lap/lid")])
        extra.CreateBody1Rel().SetTargets([Sdf.Path(f"{O}/lap/base")])

    path = _corrupt(stage, tmp_path, loop)
    verdict = validate_stage(path)
    assert len(verdict.problems) == 1, verdict.problems
    assert verdict.problems[0].startswith("newton cannot load or simulate the stage: ValueError: ")
    for v in verdict:
        assert v.checks == {"usd": True, "physics": True, "newton": None}, (v.id, v.notes)
        assert not v.ok and not v.failed
    assert main(["validate", str(path)]) == EXIT_INVALID
    assert capsys.readouterr().err.count("newton cannot load") == 1
