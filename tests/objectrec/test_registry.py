"""objectrec.registry: names to factories, the device and the options passed through."""

from __future__ import annotations

import pytest
import torch

from objectrec import Reconstructor, registry
from objectrec.eval import RigidBaseline
from objectrec.registry import (
    DeviceUnavailable,
    RegistryError,
    UnknownOption,
    UnknownReconstructor,
    create,
    parse_options,
)


class Recording:
    """A fake reconstructor that remembers the device and options it was made with."""

    name = "recording"

    def __init__(self, device: str = "cpu", confidence: float = 0.5, mirror: bool = False):
        self.device, self.confidence, self.mirror = device, confidence, mirror

    def reconstruct(self, mesh, *, category=None):
        return RigidBaseline().reconstruct(mesh, category=category)


class _EntryPoint:
    def __init__(self, factory):
        self.load = lambda: factory


@pytest.fixture
def fake(monkeypatch):
    """``fake`` installed as an entry point of ``objectrec.reconstructors``."""
    table = {**registry._entry_points(), "fake": _EntryPoint(Recording)}
    monkeypatch.setattr(registry, "_entry_points", lambda: table)
    return "fake"


@pytest.fixture
def cuda(monkeypatch):
    """A machine that has a CUDA GPU, as far as the registry can tell."""
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)


@pytest.fixture
def no_cuda(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)


def test_an_entry_point_gets_the_device_and_the_options(fake, cuda):
    made = create(fake, device="cuda", confidence=0.4)
    assert isinstance(made, Recording) and isinstance(made, Reconstructor)
    assert (made.device, made.confidence, made.mirror) == ("cuda", 0.4, False)
    assert fake in registry.available()
    assert create(fake).device == "cpu"


def test_module_attr_names_work_without_registering(cuda):
    made = create(f"{__name__}:Recording", device="cuda:0", mirror=True)
    assert (made.device, made.mirror) == ("cuda:0", True)


def test_an_unknown_option_is_named(fake):
    with pytest.raises(UnknownOption, match=r"reconstructor 'fake': unknown option 'thresh'") as e:
        create(fake, thresh=0.4)
    assert e.value.unknown == ["thresh"] and "confidence" in e.value.known
    assert isinstance(e.value, ValueError) and isinstance(e.value, TypeError)
    with pytest.raises(UnknownOption, match=r"unknown option 'nonsense' \(it takes: name\)"):
        create("rigid", nonsense=1)


def test_cuda_without_cuda_is_an_error(fake, no_cuda):
    with pytest.raises(DeviceUnavailable, match=r"device 'cuda': CUDA is not available"):
        create(fake, device="cuda")
    with pytest.raises(DeviceUnavailable, match="CUDA is not available"):
        create("rigid", device="cuda")


def test_a_device_index_that_is_not_there(fake, cuda):
    with pytest.raises(DeviceUnavailable, match=r"device 'cuda:3': there are 1 CUDA device"):
        create(fake, device="cuda:3")
    with pytest.raises(DeviceUnavailable, match="not a torch device"):
        create(fake, device="gpu")


def test_a_factory_without_a_device_runs_on_the_cpu_only(cuda):
    assert create("rigid").name == "rigid"
    with pytest.raises(UnknownOption, match=r"reconstructor 'rigid': unknown option 'device'"):
        create("rigid", device="cuda")


def test_unknown_names_list_what_there_is():
    with pytest.raises(UnknownReconstructor, match=r"unknown reconstructor 'nope' \(available: "):
        create("nope")
    with pytest.raises(UnknownReconstructor, match=r"'no_such_module:x': cannot load"):
        create("no_such_module:x")
    assert {"rigid", "oracle", "front-panels"} <= set(registry.available())


def test_a_failing_or_wrong_factory_is_a_registry_error(monkeypatch):
    def no_weights():
        raise FileNotFoundError("weights/config.json")

    monkeypatch.setitem(registry._FACTORIES, "test-no-weights", no_weights)
    monkeypatch.setitem(registry._FACTORIES, "test-not-one", object)
    with pytest.raises(RegistryError, match=r"cannot be made \(FileNotFoundError: weights/conf"):
        create("test-no-weights")
    with pytest.raises(RegistryError, match="returned object, which has no 'name'"):
        create("test-not-one")


def test_the_network_names_an_unknown_option(tmp_path):
    from objectrec.model import ModelConfig, build_model, save_checkpoint

    tiny = ModelConfig(
        grid=16, encoder_width=8, triplane=8, triplane_width=16, d2=32, queries=6,
        decoder_layers=1, ffn=64, points=256,
    )  # fmt: skip
    folder = save_checkpoint(tmp_path / "tiny", build_model(tiny))
    made = create("monoart", checkpoint=str(folder), confidence=0.3)
    assert made.config.confidence == 0.3 and next(made.model.parameters()).device.type == "cpu"
    with pytest.raises(UnknownOption, match=r"reconstructor 'monoart': unknown option 'thresh'"):
        create("monoart", checkpoint=str(folder), thresh=0.3)


def test_parse_options():
    assert parse_options(["confidence=0.4", "mirror=true", "seed=3", "name=a b"]) == {
        "confidence": 0.4, "mirror": True, "seed": 3, "name": "a b",
    }  # fmt: skip
    with pytest.raises(ValueError, match=r"--option 'nokey': expected KEY=VALUE"):
        parse_options(["nokey"])
