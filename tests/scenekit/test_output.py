"""Output safety: a build deletes no file it did not write, and publishes whole or not at all."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from assetio.collision import CollisionConfig, _Children
from scenekit import BuildOptions, build_scene
from scenekit.cli import EXIT_INPUT, EXIT_OK, main
from scenekit.output import Interrupted, OutputError, interrupt_signals, staged_output

from .conftest import LookupReconstructor, write_scene

FAST = BuildOptions(collision=CollisionConfig(method="hull"))
BUILD = ["build", "--no-collision-decomposition", "--reconstructor", "rigid"]


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _user_files(folder: Path) -> dict[str, bytes]:
    (folder / "sub").mkdir(parents=True, exist_ok=True)
    (folder / "notes.txt").write_text("mine\n")
    (folder / "sub" / "data.bin").write_bytes(b"\x00\x01")
    return _tree(folder)


def test_a_folder_that_is_not_a_build_is_refused(scene_path, tmp_path, capsys):
    out = tmp_path / "out"
    mine = _user_files(out)
    assert main([*BUILD, scene_path, "-o", str(out)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert "not a scenekit build" in err and "--force" in err
    assert _tree(out) == mine
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scene"]


def test_force_keeps_every_file_that_is_not_scenekits(scene_path, tmp_path):
    out = tmp_path / "out"
    mine = _user_files(out)
    assert main([*BUILD, scene_path, "-o", str(out), "--force"]) == EXIT_OK
    after = _tree(out)
    assert all(after[name] == data for name, data in mine.items())
    report = json.loads(after["report.json"])
    assert report["generator"] == "scenekit" and "scene.usda" in report["files"]
    assert set(after) == set(mine) | set(report["files"]) | {"report.json"}


def test_a_rebuild_replaces_its_own_files_only(tmp_path):
    scene = write_scene(tmp_path / "scene")
    out = tmp_path / "out"
    build_scene(scene, out, reconstructor=LookupReconstructor(), options=FAST)
    assert (out / "objects" / "door").is_dir()
    mine = _user_files(out)
    (out / "objects" / "door" / "my_notes.txt").write_text("keep me\n")
    data = json.loads(Path(scene).read_text())
    data["objects"] = [o for o in data["objects"] if o["id"] != "door"]  # one object less
    Path(scene).write_text(json.dumps(data))
    build_scene(scene, out, reconstructor=LookupReconstructor(), options=FAST)
    after = _tree(out)
    assert after["notes.txt"] == mine["notes.txt"] and after["sub/data.bin"] == b"\x00\x01"
    assert after["objects/door/my_notes.txt"] == b"keep me\n"
    assert not any(f.startswith("objects/door/") and "notes" not in f for f in after)
    assert not (out / "objects" / "door" / "urdf").exists()  # its emptied folders are gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scene"]


@pytest.mark.parametrize("where", ["scene", "."], ids=["scene-folder", "above-scene"])
def test_out_at_or_above_the_scene_is_refused_even_with_force(tmp_path, capsys, where):
    scene = write_scene(tmp_path / "scene")
    before = _tree(tmp_path)
    assert main([*BUILD, scene, "-o", str(tmp_path / where), "--force"]) == EXIT_INPUT
    assert "the scene's own folder or above it" in capsys.readouterr().err
    assert _tree(tmp_path) == before


def test_a_file_at_the_out_path_is_refused(scene_path, tmp_path, capsys):
    out = tmp_path / "out"
    out.write_text("a file\n")
    assert main([*BUILD, scene_path, "-o", str(out), "--force"]) == EXIT_INPUT
    assert "exists and is not a folder" in capsys.readouterr().err
    assert out.read_text() == "a file\n"


def test_an_empty_folder_is_written(scene_path, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    assert main([*BUILD, scene_path, "-o", str(out)]) == EXIT_OK
    assert (out / "scene.usda").is_file()


def test_a_failed_export_leaves_the_previous_build_as_it_was(scene_path, tmp_path, monkeypatch):
    out = tmp_path / "out"
    build_scene(scene_path, out, reconstructor=LookupReconstructor(), options=FAST)
    before = _tree(out)
    import assetio

    def broken(*_a, **_k):
        raise OSError("disk full")

    monkeypatch.setattr(assetio, "write_usd", broken)
    with pytest.raises(OSError, match="disk full"):
        build_scene(scene_path, out, reconstructor=LookupReconstructor(), options=FAST)
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scene"]


def test_a_failed_publish_is_undone(tmp_path, monkeypatch):
    out = tmp_path / "out"
    with staged_output(out) as staging:
        (staging / "a.txt").write_text("old a\n")
        (staging / "report.json").write_text(
            json.dumps({"generator": "scenekit", "files": ["a.txt"]})
        )
    mine = _user_files(out)
    real = os.rename
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        if len(calls) == 4:  # two moved aside, one moved in: then the disk fails
            raise OSError("no space left")
        real(src, dst)

    monkeypatch.setattr(os, "rename", flaky)
    with pytest.raises(OSError, match="no space"), staged_output(out) as staging:
        (staging / "a.txt").write_text("new a\n")
        (staging / "b.txt").write_text("new b\n")
        (staging / "report.json").write_text(json.dumps({"generator": "scenekit", "files": []}))
    assert len(calls) > 4  # the undo ran
    assert (out / "a.txt").read_text() == "old a\n" and not (out / "b.txt").exists()
    assert all((out / k).read_bytes() == v for k, v in mine.items())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_stale_folders_of_dead_builds_are_removed(scene_path, tmp_path):
    from scenekit.output import _HOST

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    stale = tmp_path / f".out.partial-{_HOST}-{dead.stdout.strip()}-x1"
    live = tmp_path / f".out.partial-{_HOST}-{os.getpid()}-x2"
    other = tmp_path / ".unrelated.partial-zz"
    for folder in (stale, live, other):
        folder.mkdir()
    assert main([*BUILD, scene_path, "-o", str(tmp_path / "out")]) == EXIT_OK
    assert not stale.exists() and live.is_dir() and other.is_dir()


def test_a_swallowed_signal_still_stops_the_publish(tmp_path):
    out = tmp_path / "out"
    with interrupt_signals(), pytest.raises(Interrupted), staged_output(out) as staging:
        (staging / "report.json").write_text("{}")
        try:  # a library that catches everything, as pxr's first import once did
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)
        except BaseException:
            pass
    assert list(tmp_path.iterdir()) == []


def test_output_error_is_a_scene_error():
    from assetio.errors import SceneError

    assert issubclass(OutputError, SceneError)


_SLOW_BUILD = """
import sys, time
from pathlib import Path
import scenekit.pipeline
from scenekit.cli import main

class Slow:
    name = "slow"
    def reconstruct(self, mesh, *, category=None):
        Path(sys.argv[2]).write_text("started")
        time.sleep(60)

scenekit.pipeline.get_reconstructor = lambda *a, **k: Slow()
sys.exit(main(["build", sys.argv[1], "-o", sys.argv[3], "--no-collision-decomposition"]))
"""


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_ends_the_build_at_once_with_nothing_published(tmp_path, signum, code):
    scene = write_scene(tmp_path / "scene")
    flag, out = tmp_path / "started", tmp_path / "out"
    script = tmp_path / "slow.py"
    script.write_text(textwrap.dedent(_SLOW_BUILD))
    proc = subprocess.Popen([sys.executable, str(script), scene, str(flag), str(out)])
    deadline = time.monotonic() + 120
    while not flag.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    assert flag.exists(), "the build never reached the reconstructor"
    proc.send_signal(signum)
    assert proc.wait(timeout=20) == code
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene", "slow.py", "started"]


def test_stopping_kills_running_children_at_once():
    children = _Children()
    result = {}

    def run():
        cmd = [sys.executable, "-c", "import time; time.sleep(60)"]
        result["done"] = children.run(cmd, b"", timeout=60)

    thread = threading.Thread(target=run)
    thread.start()
    time.sleep(1.0)
    start = time.monotonic()
    children.stop()
    thread.join(timeout=10)
    assert not thread.is_alive() and time.monotonic() - start < 10
    assert result["done"].returncode == -signal.SIGKILL
    with pytest.raises(RuntimeError, match="stopped"):
        children.run([sys.executable, "-c", "pass"], b"", timeout=5)


_ORPHAN = """
import os, subprocess, sys
watch = "import sys, time; from assetio.processes import exit_with_parent as e; "
child = subprocess.Popen([sys.executable, "-c", watch + "e(int(sys.argv[1])); time.sleep(60)",
                          str(os.getpid())])
print(child.pid, flush=True)
import time; time.sleep(60)
"""


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "State:\tZ" in state  # ended, not yet reaped by whoever adopted it


def test_a_child_does_not_outlive_its_killed_parent():
    parent = subprocess.Popen([sys.executable, "-c", _ORPHAN], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.kill()  # the child may still be starting: it must end all the same
    parent.wait()
    deadline = time.monotonic() + 10
    while not _gone(child) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _gone(child)


def _modes(folder: Path) -> dict[str, tuple[bool, int]]:
    """relative path -> (is a folder, its mode), for ``folder`` and all below it."""
    every = [folder, *folder.rglob("*")]
    return {str(p.relative_to(folder)): (p.is_dir(), stat.S_IMODE(p.stat().st_mode)) for p in every}


def test_a_build_is_readable_by_all(tmp_path):
    """Files 0644, folders 0755 (the build folder too), whatever the umask, new or rebuilt."""
    scene = write_scene(tmp_path / "scene")
    out = tmp_path / "out"
    old = os.umask(0o077)
    try:
        build_scene(scene, out, reconstructor=LookupReconstructor(), options=FAST)
        first = _modes(out)
        data = json.loads(Path(scene).read_text())
        data["objects"][0]["id"] = "cab2"  # a rebuild into the folder, with a new object
        Path(scene).write_text(json.dumps(data))
        build_scene(scene, out, reconstructor=LookupReconstructor(), options=FAST)
        second = _modes(out)
    finally:
        os.umask(old)
    assert "objects/cab/cab.usda" in first and "objects/cab2/cab2.usda" in second
    for modes in (first, second):
        wrong = {
            name: oct(mode)
            for name, (folder, mode) in modes.items()
            if mode != (0o755 if folder else 0o644)
        }
        assert wrong == {}
