"""Recipes: one JSON file, one network (``objectrec/configs/<name>.json``).

A recipe has three sections, each read strictly (an unknown key is an error):

- ``model``: every :class:`~objectrec.model.ModelConfig` field;
- ``train``: :class:`~objectrec.train.TrainConfig` fields, without the run's
  ``data`` and ``out`` folders (``objectrec train --data ... --out ...``);
- ``data``: the :class:`~objectrec.data.shards.DatasetSpec` of the training
  data (``objectrec data generate`` with those values makes it).

``monoart.json`` is the shipped network: its ``model`` section is
``objectrec/weights/config.json``'s, and its ``train`` section the recipe of
that checkpoint's last step (a fine-tune from the checkpoint before it).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from objectrec.errors import ObjectrecError
from objectrec.model.config import ModelConfig

from .config import TrainConfig

__all__ = ["RECIPES", "Recipe", "RecipeError", "load_recipe", "recipe_path"]

RECIPES = Path(__file__).resolve().parent.parent / "configs"
"""The folder of the recipes shipped with the package (``objectrec/configs``)."""

_SECTIONS = ("model", "train", "data")
_RUN_FIELDS = ("data", "out")
"""TrainConfig fields that name a run's folders, not part of a recipe."""


class RecipeError(ObjectrecError, ValueError):
    """A recipe is missing or does not describe a network."""


@dataclass(frozen=True)
class Recipe:
    """A network, how to train it and on what data.

    Attributes:
        model: the network's configuration.
        train: how to train it (``data`` and ``out`` empty: the run's to give).
        data: the ``DatasetSpec`` JSON of the training data (a dict, so that
            reading a recipe needs none of the data tools).
    """

    model: ModelConfig
    train: TrainConfig
    data: dict[str, Any]

    def dataset_spec(self):
        """``data`` as a :class:`~objectrec.data.shards.DatasetSpec`."""
        from objectrec.data.observation import ObservationConfig
        from objectrec.data.shards import DatasetSpec

        values = dict(self.data)
        values["observation"] = ObservationConfig(**values.get("observation", {}))
        return DatasetSpec(**values)


def recipe_path(name: str | Path) -> Path:
    """``objectrec/configs/<name>.json`` for a bare name, else ``name`` as a path."""
    text = str(name)
    if "/" not in text and "\\" not in text and not text.endswith(".json"):
        return RECIPES / f"{text}.json"
    return Path(name)


def load_recipe(name: str | Path) -> Recipe:
    """The recipe ``name`` (see :func:`recipe_path`); a :class:`RecipeError` says what is wrong."""
    path = recipe_path(name)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError as e:
        known = ", ".join(sorted(p.stem for p in RECIPES.glob("*.json")))
        raise RecipeError(f"{path}: no such recipe (shipped: {known})") from e
    except json.JSONDecodeError as e:
        raise RecipeError(f"{path}: not valid JSON ({e})") from e
    if not isinstance(data, dict) or sorted(data) != sorted(_SECTIONS):
        got = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise RecipeError(f"{path}: expected the sections {list(_SECTIONS)}, got {got}")
    train = data["train"]
    _check_keys(path, "model", data["model"], {f.name for f in fields(ModelConfig)})
    allowed = {f.name for f in fields(TrainConfig)} - set(_RUN_FIELDS)
    _check_keys(path, "train", train, allowed)
    if not isinstance(data["data"], dict):
        raise RecipeError(f"{path}: data: expected an object")
    try:
        model = ModelConfig.from_dict(data["model"])
        train_cfg = TrainConfig.from_dict(train)
    except (TypeError, ValueError) as e:
        raise RecipeError(f"{path}: {e}") from e
    return Recipe(model, train_cfg, dict(data["data"]))


def _check_keys(path: Path, section: str, values: Any, allowed: set[str]) -> None:
    if not isinstance(values, dict):
        raise RecipeError(f"{path}: {section}: expected an object")
    unknown = sorted(set(values) - allowed)
    if unknown:
        raise RecipeError(f"{path}: {section}: unknown fields {unknown}")
