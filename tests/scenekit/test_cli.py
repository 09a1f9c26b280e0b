"""The ``scenekit`` command line (until ``scenekit build`` exists: ``export-example``)."""

from __future__ import annotations

import pytest
from pxr import Usd, UsdPhysics

from assetio import examples, read_urdf
from scenekit.cli import main


def test_export_example_writes_loadable_files(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["export-example", "cabinet", "-o", str(out), "--no-collision-decomposition"]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [
        str(out / "cabinet.usda"),
        str(out / "urdf" / "cabinet.urdf"),
        str(out / "mjcf" / "cabinet.xml"),
    ]
    stage = Usd.Stage.Open(str(out / "cabinet.usda"))
    joints = [p for p in stage.Traverse() if p.IsA(UsdPhysics.Joint)]
    assert len(joints) == 5  # four moving parts and the root's fixed joint
    urdf = read_urdf(out / "urdf" / "cabinet.urdf")
    want = examples.cabinet()
    assert {(j.name, j.type) for j in urdf.joints} == {(j.name, j.type) for j in want.joints}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp folder left


def test_failed_export_leaves_nothing_and_exits_1(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["export-example", "laptop", "-o", str(blocker / "out")]) == 1
    assert "scenekit export-example:" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_bad_command_line_exits_2():
    with pytest.raises(SystemExit) as e:
        main(["export-example", "sofa", "-o", "x"])
    assert e.value.code == 2


def test_an_unexpected_error_is_a_one_line_bug_report(tmp_path, capsys, monkeypatch):
    import assetio.scene

    def broken(path):
        raise RuntimeError("boom\n  in the middle")

    monkeypatch.setattr(assetio.scene, "load_scene", broken)
    out = tmp_path / "out"
    assert main(["build", str(tmp_path / "scene.json"), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err == (
        "scenekit build: internal error, a bug in scenekit: RuntimeError: boom in the middle "
        "(please report it as a scenekit issue, with the command and its output run again "
        "with -v)\n"
    )
    assert not out.exists()
    with pytest.raises(RuntimeError, match="boom"):  # -v: the traceback, for the report
        main(["-v", "build", str(tmp_path / "scene.json"), "-o", str(out)])
