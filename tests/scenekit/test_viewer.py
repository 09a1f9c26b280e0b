"""Seeing it: rendered states differ where the part moves; the web viewer loads and moves."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess

import numpy as np
import pytest
from PIL import Image

from assetio import read_urdf
from assetio.collision import CollisionConfig
from scenekit import BuildOptions, build_scene
from scenekit.cli import EXIT_OK, main
from scenekit.render import object_states, render_object_strip

from .conftest import LookupReconstructor


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    from .conftest import write_scene

    root = tmp_path_factory.mktemp("view")
    out = root / "out"
    build_scene(
        write_scene(root / "scene"),
        out,
        reconstructor=LookupReconstructor(),
        options=BuildOptions(collision=CollisionConfig(method="hull"), previews=True),
    )
    return out


def test_rendered_states_differ_where_the_moving_part_is(build):
    obj = read_urdf(build / "objects" / "lap" / "urdf" / "lap.urdf")  # a base and a lid
    strip, ids = render_object_strip(obj, states=6, size=160)
    assert strip.shape == (160, 6 * 160, 3)
    first, last = strip[:, :160], strip[:, -160:]
    changed = np.any(first != last, axis=-1)
    assert changed.mean() > 0.02  # the lid swings through a visible part of the view
    base = [link.name for link in obj.links].index(obj.root.name)
    lid_seen = ((ids[0] >= 0) & (ids[0] != base)) | ((ids[-1] >= 0) & (ids[-1] != base))
    assert (changed & ~lid_seen).mean() < 0.002  # what changed is where the lid is or was
    still = strip[:, :160] == strip[:, 160:320]
    assert not np.all(still)


def test_states_span_each_joints_range(build):
    obj = read_urdf(build / "objects" / "cab" / "urdf" / "cab.urdf")
    states = object_states(obj, 6)
    assert states[0] == {j.name: 0.0 for j in obj.movable_joints}
    for joint in obj.movable_joints:
        assert states[-1][joint.name] == pytest.approx(joint.limits[1])
    with pytest.raises(ValueError, match="at least 2"):
        object_states(obj, 1)


def test_build_previews_are_linked_in_the_report(build, capsys):
    report = json.loads((build / "report.json").read_text())
    for entry in report["objects"]:
        assert entry["preview"] == f"previews/{entry['id']}.png"
        assert Image.open(build / entry["preview"]).size == (6 * 240, 240 + 20)
    (build / "previews" / "lap.png").unlink()
    assert main(["render", str(build), "--object", "lap", "--states", "3", "--size", "64"]) == 0
    assert Image.open(build / "previews" / "lap.png").size == (3 * 64, 64 + 20)
    assert main(["render", str(build), "--object", "nope"]) != EXIT_OK
    assert "no object 'nope'" in capsys.readouterr().err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _screenshot(url: str, path) -> np.ndarray:
    subprocess.run(
        [
            shutil.which("chromium"), "--headless", "--no-sandbox", "--disable-gpu",
            "--enable-unsafe-swiftshader", "--disable-background-networking",
            "--virtual-time-budget=30000", "--window-size=800,600", f"--screenshot={path}", url,
        ],
        check=True, capture_output=True, timeout=180,
    )  # fmt: skip
    return np.asarray(Image.open(path).convert("RGB"), dtype=float)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
def test_viewer_page_loads_and_a_slider_moves_the_part(build, tmp_path):
    pytest.importorskip("viser")
    from scenekit.viewer import SceneViewer

    viewer = SceneViewer(build, port=_free_port())
    try:
        url = f"http://127.0.0.1:{viewer.port}"
        assert set(viewer.sliders) >= {("cab", "door_left_hinge"), ("lap", "lid_hinge")}
        before = _screenshot(url, tmp_path / "before.png")
        assert before.std() > 10  # not blank
        viewer.set_joint("cab", "door_left_hinge", 1.5)
        viewer.set_joint("cab", "drawer_0_slide", 0.6)
        assert viewer.q["cab"]["drawer_0_slide"] == pytest.approx(0.35 * 1.2)  # clamped
        after = _screenshot(url, tmp_path / "after.png")
    finally:
        viewer.close()
    changed = np.any(np.abs(before - after) > 30, axis=-1)
    assert changed.mean() > 0.002


def test_viewer_refuses_a_port_in_use(build, capsys):
    pytest.importorskip("viser")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["view", str(build), "--port", str(port)]) == 2
    assert f"port {port} on 127.0.0.1 is in use" in capsys.readouterr().err


def test_viewer_reads_nothing_outside_the_build(build, tmp_path, capsys):
    pytest.importorskip("viser")
    out = tmp_path / "out"
    shutil.copytree(build, out)
    report = json.loads((out / "report.json").read_text())
    report["objects"][0]["id"] = "../../elsewhere"
    (out / "report.json").write_text(json.dumps(report))
    assert main(["view", str(out), "--port", str(_free_port())]) == 3
    assert "'objects/../../elsewhere" in capsys.readouterr().err


def test_viewer_warns_about_a_host_other_machines_reach(build, capsys, monkeypatch):
    import scenekit.viewer

    def refuse(*_a, **_k):  # stop before serving anything
        raise OSError("not started in this test")

    monkeypatch.setattr(scenekit.viewer, "SceneViewer", refuse)
    assert main(["view", str(build), "--host", "0.0.0.0"]) == 2
    assert "warning: --host 0.0.0.0 serves the build to other machines" in capsys.readouterr().err
    assert main(["view", str(build), "--host", "127.0.0.1"]) == 2
    assert "warning" not in capsys.readouterr().err
