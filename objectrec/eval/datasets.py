"""Where evaluation objects come from, named by a short spec string.

=========================  ==================================================
spec                       objects
=========================  ==================================================
``examples``               the hand-built objects of :mod:`assetio.examples`
``procedural:SPLIT``       procedural objects of a split (``train``, ``val``,
                           ``test``), generated on the fly: the objects
                           ``objectrec.data.shards.plan`` assigns the split
                           (its seed range; ``test`` cycles through every
                           variant, held-out ones included), ``per_category``
                           (default 8) of each category
``shards:DIR``             the objects of a shard directory (its
                           ``dataset.json``), regenerated with its
                           observation settings
``partnet:DIR`` or ``DIR``  a folder of PartNet-Mobility objects (one
                           sub-folder with ``mobility.urdf`` each), loaded by
                           ``objectrec.data.partnet.load_partnet``
=========================  ==================================================

A dataset is a small, picklable sequence of *keys*; ``load(i)`` builds the
:class:`~.samples.EvalSample` (so worker processes build their own). Each true
object is first turned by ``yaw`` degrees about +Z through its bbox centre
(``"random"``: a uniform yaw per object, seeded by its observation seed),
then observed by the named mesher of :mod:`objectrec.data.meshers`
(``fused``, the training fuser's single surface, by default; ``plain``, the
true link surfaces; ``mc``, ``coarse``, ``noisy``). The ground truth, turned
with it, is mapped into the observation's frame.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import logging
from collections.abc import Callable
from pathlib import Path

import numpy as np

from assetio import ArticulatedObject
from objectrec.data.meshers import MESHERS, turn
from objectrec.data.observation import ObservationConfig, transform_object

from ..errors import ObjectrecError
from .samples import DEFAULT_OBSERVATION_POINTS, EvalSample

__all__ = ["Dataset", "DatasetError", "open_dataset", "parse_yaw"]

log = logging.getLogger(__name__)


class DatasetError(ObjectrecError, ValueError):
    """A dataset spec names nothing that can be loaded."""


@dataclasses.dataclass(frozen=True)
class Dataset:
    """A list of objects to evaluate on.

    Attributes:
        name: the spec it was opened from.
        keys: ``(name, category, loader_args, obs_seed)`` per object;
            loader_args is what ``loader`` needs to build the object, obs_seed
            seeds its observation (``seed`` is added).
        loader: module-level function ``loader(*loader_args) -> ArticulatedObject``.
        mesher: the name in :data:`objectrec.data.meshers.MESHERS` each object is observed with.
        yaw: degrees about +Z each object is turned by before it is observed,
            or ``"random"`` (uniform in [0, 360) per object, seeded).
        points: labelled observation points per object.
        seed: added to every object's observation seed.
        observation: other ``ObservationConfig`` fields for the observation.
    """

    name: str
    keys: tuple[tuple[str, str | None, tuple, int], ...]
    loader: Callable[..., ArticulatedObject]
    mesher: str = "fused"
    yaw: float | str = 0.0
    points: int = DEFAULT_OBSERVATION_POINTS
    seed: int = 0
    observation: tuple[tuple[str, object], ...] = ()

    def __len__(self) -> int:
        return len(self.keys)

    def head(self, n: int | None) -> Dataset:
        """The first ``n`` objects (all when ``n`` is None)."""
        if n is None:
            return self
        return dataclasses.replace(self, keys=self.keys[:n])

    def load(self, i: int) -> EvalSample:
        name, category, args, obs_seed = self.keys[i]
        obj = self.loader(*args)
        yaw = self.yaw
        if yaw == "random":
            yaw = float(np.random.default_rng([self.seed + obs_seed, 28]).uniform(0.0, 360.0))
        return make_sample(
            obj,
            name=name,
            category=category,
            mesher=self.mesher,
            yaw=float(yaw),
            points=self.points,
            seed=self.seed + obs_seed,
            observation=dict(self.observation),
        )


def make_sample(
    obj: ArticulatedObject,
    *,
    name: str,
    category: str | None,
    mesher: str = "fused",
    yaw: float = 0.0,
    points: int = DEFAULT_OBSERVATION_POINTS,
    seed: int = 0,
    observation: dict | None = None,
) -> EvalSample:
    """The :class:`EvalSample` of ``obj`` turned by ``yaw`` degrees, seen by ``mesher``."""
    if mesher not in MESHERS:
        raise DatasetError(f"unknown mesher {mesher!r} (known: {', '.join(MESHERS)})")
    # the points score the masks, so they are drawn by area whatever the
    # shards were sampled with (the reconstructor samples its own)
    settings = {**(observation or {}), "points": points, "crease_share": 0.0}
    obj = turn(obj, yaw)
    obs = MESHERS[mesher](obj, ObservationConfig(**settings), seed)
    gt = obj if np.allclose(obs.transform, np.eye(4)) else transform_object(obj, obs.transform)
    return EvalSample(name, category, gt, obs.mesh, obs.points, obs.labels)


def parse_yaw(text: str) -> float | str:
    """``"random"`` or degrees about +Z (``--yaw``); a ValueError names what was wrong."""
    if text == "random":
        return text
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"yaw {text!r}: expected degrees or 'random'") from None
    if not np.isfinite(value):
        raise ValueError(f"yaw {text!r}: expected a finite number of degrees")
    return value


# --- sources --------------------------------------------------------------------


def _example(name: str) -> ArticulatedObject:
    from assetio import examples

    return getattr(examples, name)()


def _examples() -> list[tuple[str, str | None, tuple, int]]:
    keys = []
    for k, name in enumerate(("cabinet", "laptop", "door_with_handle")):
        obj = _example(name)
        keys.append((obj.name, obj.category, (name,), k))
    return keys


def _procedural(category: str, seed: int, variant: str | None) -> ArticulatedObject:
    from objectrec.data import procedural

    return procedural.generate(category, seed, variant=variant)


def _shards_module(what: str):
    try:
        return importlib.import_module("objectrec.data.shards")
    except ImportError as e:
        raise DatasetError(f"{what}: objectrec.data.shards unavailable ({e})") from e


def _plan_keys(spec) -> list[tuple[str, str | None, tuple, int]]:
    # observed with the object's own seed, as objectrec.data.shards.make_record does
    return [
        (f"{o.category}_{o.variant}_{o.seed}", o.category, (o.category, o.seed, o.variant), o.seed)
        for o in _shards_module(spec.split).plan(spec)
    ]


def _procedural_keys(split: str, per_category: int | None) -> list[tuple]:
    shards = _shards_module(f"procedural:{split}")
    try:
        procedural = importlib.import_module("objectrec.data.procedural")
    except ImportError as e:
        raise DatasetError(
            f"procedural:{split}: objectrec.data.procedural unavailable ({e})"
        ) from e
    if split not in shards.SPLITS:
        raise DatasetError(f"procedural:{split}: unknown split (known: {', '.join(shards.SPLITS)})")
    categories = tuple(procedural.CATEGORIES)
    n = 8 if per_category is None else per_category
    spec = shards.DatasetSpec(split=split, categories=categories, count=n * len(categories))
    return _plan_keys(spec)


def _shard_dir_keys(root: Path) -> tuple[list[tuple], dict]:
    shards = _shards_module(str(root))
    try:
        spec = shards.read_spec(root)
    except shards.ShardError as e:
        raise DatasetError(f"cannot read a dataset spec: {e}") from e
    return _plan_keys(spec), dataclasses.asdict(spec.observation)


def _partnet(path: str) -> ArticulatedObject:
    from objectrec.data.partnet import load_partnet

    return load_partnet(Path(path))


def _partnet_keys(root: Path) -> list[tuple[str, str | None, tuple, int]]:
    if not root.is_dir():
        raise DatasetError(f"{root}: not a folder")
    try:
        partnet = importlib.import_module("objectrec.data.partnet")
    except ImportError as e:
        raise DatasetError(f"{root}: the PartNet-Mobility loader is unavailable ({e})") from e
    folders = partnet.partnet_folders(root)
    if not folders:
        raise DatasetError(f"{root}: no sub-folder with a mobility.urdf")
    return [
        (folder.name, _partnet_category(folder), (str(folder),), k)
        for k, folder in enumerate(folders)
    ]


def _partnet_category(folder: Path) -> str | None:
    meta = folder / "meta.json"
    if meta.is_file():
        try:
            return json.loads(meta.read_text()).get("model_cat")
        except (OSError, ValueError):
            pass
    return folder.name.rsplit("_", 1)[0] or None


def open_dataset(
    spec: str,
    *,
    per_category: int | None = None,
    mesher: str = "fused",
    yaw: float | str = 0.0,
    points: int = DEFAULT_OBSERVATION_POINTS,
    seed: int = 0,
) -> Dataset:
    """The dataset named by ``spec`` (see the module doc).

    ``per_category`` caps the objects of each category of a procedural split;
    ``mesher`` and ``yaw`` say how each object is observed (:class:`Dataset`).
    """
    if mesher not in MESHERS:
        raise DatasetError(f"unknown mesher {mesher!r} (known: {', '.join(MESHERS)})")
    if yaw != "random" and not isinstance(yaw, int | float):
        raise DatasetError(f"yaw {yaw!r}: expected degrees or 'random'")
    observation: dict = {}
    if spec == "examples":
        keys, loader = _examples(), _example
    elif spec.startswith("procedural:"):
        keys, loader = _procedural_keys(spec.partition(":")[2], per_category), _procedural
    elif spec.startswith("shards:"):
        keys, observation = _shard_dir_keys(Path(spec.partition(":")[2]))
        loader = _procedural
        observation.pop("points", None)
    else:
        root = Path(spec.partition(":")[2] if spec.startswith("partnet:") else spec)
        keys, loader = _partnet_keys(root), _partnet
    return Dataset(
        spec,
        tuple(keys),
        loader,
        mesher=mesher,
        yaw=yaw,
        points=points,
        seed=seed,
        observation=tuple(sorted(observation.items())),
    )
