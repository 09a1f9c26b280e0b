"""scenekit validate: a verdict per object from validators, the physics parser and Newton."""

from __future__ import annotations

import pytest

from assetio.collision import CollisionConfig
from scenekit import BuildOptions, build_scene
from scenekit.cli import EXIT_INVALID, EXIT_OK, main
from scenekit.validate import validate_stage

from .conftest import LookupReconstructor

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def stage(tmp_path_factory):
    pytest.importorskip("newton")
    from .conftest import write_scene

    root = tmp_path_factory.mktemp("validate")
    options = BuildOptions(collision=CollisionConfig(method="hull"), formats=("usd",))
    build_scene(write_scene(root / "scene"), root / "out", reconstructor=LookupReconstructor(),
                options=options)  # fmt: skip
    return root / "out" / "scene.usda"


def test_every_object_passes_and_first_joints_move(stage):
    verdicts = {v.id: v for v in validate_stage(stage)}
    assert set(verdicts) == {"cab", "lap", "door"}
    for v in verdicts.values():
        assert v.ok, (v.id, v.checks, v.notes)
    cab = verdicts["cab"].driven
    assert cab["joint"].startswith("/World/Objects/cab/joints/")
    assert abs(cab["reached"] - cab["target"]) <= 0.5 * abs(cab["target"])
    assert verdicts["door"].driven is None  # rigid: nothing to drive


def test_the_joint_of_the_largest_travel_is_driven(stage, tmp_path):
    """Doors turned into 1-degree flaps (5 mm at 0.3 m): a drawer (0.35 m of
    slide, the first by path of the two) is driven instead, and reaches its target."""
    from pxr import Usd, UsdPhysics

    small = tmp_path / "small.usda"
    s = Usd.Stage.Open(str(stage))
    s.GetRootLayer().Export(str(small))
    s = Usd.Stage.Open(str(small))
    joints = s.GetPrimAtPath("/World/Objects/cab/joints").GetChildren()
    hinges = [UsdPhysics.RevoluteJoint(p) for p in joints if p.IsA(UsdPhysics.RevoluteJoint)]
    assert len(hinges) == 2
    for hinge in hinges:
        hinge.GetLowerLimitAttr().Set(0.0)
        hinge.GetUpperLimitAttr().Set(1.0)
    s.GetRootLayer().Save()
    before = {v.id: v for v in validate_stage(stage)}["cab"].driven
    after = {v.id: v for v in validate_stage(small)}["cab"]
    assert before["joint"].endswith("door_left_hinge")
    assert after.driven["joint"].endswith("drawer_0_slide"), after.driven
    assert after.ok, (after.checks, after.notes)


def test_a_broken_joint_fails_its_object_only(stage, tmp_path, capsys):
    from pxr import Sdf, Usd, UsdPhysics

    broken = tmp_path / "broken.usda"
    s = Usd.Stage.Open(str(stage))
    s.GetRootLayer().Export(str(broken))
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
