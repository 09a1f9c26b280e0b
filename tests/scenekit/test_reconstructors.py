"""scenekit.get_reconstructor: the device and options reach the reconstructor, once per key."""

from __future__ import annotations

import json

import pytest
import torch

from assetio.collision import CollisionConfig
from objectrec import registry
from objectrec.registry import DeviceUnavailable, UnknownOption
from scenekit import BuildOptions, build_scene
from scenekit.reconstructors import clear_cache, get_reconstructor

from .conftest import LookupReconstructor

MADE: list[dict] = []


class Recording(LookupReconstructor):
    """The lookup double, made through the registry; records what it was made with."""

    def __init__(self, device: str = "cpu", confidence: float = 0.5):
        super().__init__(name="fake")
        self.device, self.confidence = device, confidence
        MADE.append({"device": device, "confidence": confidence})


class _EntryPoint:
    def __init__(self, factory):
        self.load = lambda: factory


@pytest.fixture(autouse=True)
def fake(monkeypatch):
    """``fake`` installed as an entry point, a fresh cache, nothing made yet."""
    table = {**registry._entry_points(), "fake": _EntryPoint(Recording)}
    monkeypatch.setattr(registry, "_entry_points", lambda: table)
    clear_cache()
    MADE.clear()
    yield
    clear_cache()


@pytest.fixture
def cuda(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)


def test_the_device_and_the_options_arrive(cuda):
    r = get_reconstructor("fake", device="cuda", options={"confidence": 0.4})
    assert (r.device, r.confidence) == ("cuda", 0.4)
    assert MADE == [{"device": "cuda", "confidence": 0.4}]


def test_one_per_name_device_and_options(cuda):
    a = get_reconstructor("fake", "cuda", {"confidence": 0.4})
    assert get_reconstructor("fake", device="cuda", options={"confidence": 0.4}) is a
    assert get_reconstructor("fake", "cpu", {"confidence": 0.4}) is not a
    assert get_reconstructor("fake", "cuda", {"confidence": 0.3}) is not a
    assert get_reconstructor("fake", "cuda") is not a
    assert len(MADE) == 4


def test_an_unknown_option_is_a_clear_error():
    with pytest.raises(UnknownOption, match=r"reconstructor 'fake': unknown option 'thresh'"):
        get_reconstructor("fake", options={"thresh": 0.4})


def test_cuda_without_cuda_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    for name in ("fake", "auto", "rigid"):
        with pytest.raises(DeviceUnavailable, match=r"device 'cuda': CUDA is not available"):
            get_reconstructor(name, device="cuda")
    assert MADE == []


def test_auto_without_the_network_is_rigid_on_the_cpu(monkeypatch, cuda, caplog):
    monkeypatch.setattr(registry, "_entry_points", lambda: {})
    assert get_reconstructor("auto", device="cuda").name == "rigid"
    assert "the articulation network is not installed" in caplog.text


def test_build_scene_hands_its_device_to_the_reconstructor(scene_path, tmp_path, cuda):
    options = BuildOptions(
        collision=CollisionConfig(method="hull"), reconstructor="fake", device="cuda"
    )
    report = build_scene(scene_path, tmp_path / "out", options=options)
    assert report.ok and MADE == [{"device": "cuda", "confidence": 0.5}]
    assert json.loads((tmp_path / "out" / "report.json").read_text())["ok"] is True


def test_cli_device_and_options_reach_the_reconstructor(scene_path, tmp_path, cuda):
    from scenekit.cli import EXIT_OK, main

    args = ["build", scene_path, "-o", str(tmp_path / "out"), "--no-collision-decomposition"]
    assert main([*args, "--reconstructor", "fake", "--device", "cuda", "-O", "confidence=0.4"]) == (
        EXIT_OK
    )
    assert MADE == [{"device": "cuda", "confidence": 0.4}]


def test_cli_cuda_without_cuda_exits_2_with_nothing_written(scene_path, tmp_path, capsys):
    from scenekit.cli import EXIT_USAGE, main

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    out = tmp_path / "out"
    assert main(["build", scene_path, "-o", str(out), "--device", "cuda"]) == EXIT_USAGE
    assert "CUDA is not available" in capsys.readouterr().err
    assert not out.exists() and MADE == []


@pytest.mark.parametrize(
    ("option", "message"),
    [("thresh=0.4", "unknown option 'thresh'"), ("confidence", "expected KEY=VALUE")],
)
def test_cli_bad_reconstructor_options_exit_2(scene_path, tmp_path, capsys, option, message):
    from scenekit.cli import EXIT_USAGE, main

    out = tmp_path / "out"
    args = ["build", scene_path, "-o", str(out), "--reconstructor", "fake", "-O", option]
    assert main(args) == EXIT_USAGE
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_broken_checkpoint_does_not_block_a_scene_with_nothing_to_reconstruct(
    tmp_path, monkeypatch
):
    from .conftest import write_scene

    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "config.json").write_text('{"model": {"d2": 65536}}')
    monkeypatch.setenv("OBJECTREC_CHECKPOINT", str(broken))
    scene = write_scene(tmp_path / "rigid", [
        {"id": "cab", "mesh": "cabinet.obj", "articulated": False},
        {"id": "lap", "mesh": "laptop.obj", "articulated": False},
    ])  # fmt: skip
    options = BuildOptions(collision=CollisionConfig(method="hull"), reconstructor="monoart")
    report = build_scene(scene, tmp_path / "out", options=options)
    assert report.ok and [o.status for o in report.objects] == ["rigid", "rigid"]
    with pytest.raises(registry.RegistryError, match=r"d2: must be an integer <= 512, got 65536"):
        get_reconstructor("monoart")
