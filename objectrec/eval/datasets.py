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
object is observed the way the reconstructor will see it: the data package's
fused single surface (:func:`objectrec.data.observation.observe`) when
``fused=True`` and available, else :func:`.samples.observe`'s plain surface.
The ground truth is mapped into the observation's frame.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import logging
from collections.abc import Callable
from pathlib import Path

from assetio import ArticulatedObject

from ..errors import ObjectrecError
from .samples import DEFAULT_OBSERVATION_POINTS, EvalSample, observe

__all__ = ["Dataset", "DatasetError", "open_dataset"]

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
        fused: observe through the data package's fused surface when available.
        points: labelled observation points per object.
        seed: added to every object's observation seed.
        observation: other ``ObservationConfig`` fields for the fused observation.
    """

    name: str
    keys: tuple[tuple[str, str | None, tuple, int], ...]
    loader: Callable[..., ArticulatedObject]
    fused: bool = True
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
        return make_sample(
            obj,
            name=name,
            category=category,
            fused=self.fused,
            points=self.points,
            seed=self.seed + obs_seed,
            observation=dict(self.observation),
        )


def make_sample(
    obj: ArticulatedObject,
    *,
    name: str,
    category: str | None,
    fused: bool = True,
    points: int = DEFAULT_OBSERVATION_POINTS,
    seed: int = 0,
    observation: dict | None = None,
) -> EvalSample:
    """The :class:`EvalSample` of ``obj``, observed as described in the module doc."""
    if fused:
        try:
            from objectrec.data.observation import ObservationConfig, transform_object
            from objectrec.data.observation import observe as fused_observe
        except ImportError as e:
            log.warning("fused observation unavailable (%s); using the plain surface", e)
        else:
            # the points score the masks, so they are drawn by area whatever the
            # shards were sampled with (the reconstructor samples its own)
            settings = {**(observation or {}), "points": points, "crease_share": 0.0}
            config = ObservationConfig(**settings)
            obs = fused_observe(obj, config, seed=seed)
            return EvalSample(
                name=name,
                category=category,
                gt=transform_object(obj, obs.transform),
                mesh=obs.mesh,
                points=obs.points,
                labels=obs.labels,
            )
    sample = observe(obj, n_points=points, seed=seed, name=name)
    return EvalSample(name, category, sample.gt, sample.mesh, sample.points, sample.labels)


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
    fused: bool = True,
    points: int = DEFAULT_OBSERVATION_POINTS,
    seed: int = 0,
) -> Dataset:
    """The dataset named by ``spec`` (see the module doc).

    ``per_category`` caps the objects of each category of a procedural split.
    """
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
        fused=fused,
        points=points,
        seed=seed,
        observation=tuple(sorted(observation.items())),
    )
