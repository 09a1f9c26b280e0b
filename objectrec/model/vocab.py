"""The fixed vocabularies the network predicts over.

They are part of a checkpoint's contract (the class heads index them), so
they are constants here rather than read from a dataset: a shard directory
with an extra label maps it to "unknown" (-1) instead of shifting every
index.
"""

from __future__ import annotations

__all__ = ["CATEGORIES", "PART_CLASSES", "class_index"]

CATEGORIES: tuple[str, ...] = (
    "StorageFurniture",
    "Table",
    "Refrigerator",
    "Dishwasher",
    "Oven",
    "WashingMachine",
    "Microwave",
    "Safe",
    "Laptop",
    "Door",
    "Window",
    "Faucet",
    "Toilet",
    "Lamp",
    "Box",
    "TrashCan",
    "Bucket",
    "Kettle",
    "Suitcase",
    "KitchenPot",
)
"""Object categories of the auxiliary category head (PartNet-Mobility names)."""

PART_CLASSES: tuple[str, ...] = (
    "base",
    "body",
    "frame",
    "door",
    "rotation_door",
    "slider_door",
    "drawer",
    "lid",
    "handle",
    "knob",
    "button",
    "dial",
    "lever",
    "screen",
    "seat",
    "wheel",
    "caster",
    "arm",
    "lamp_head",
    "pedal",
    "rack",
    "sash",
    "spout",
    "turntable",
    "helper",
)
"""Semantic part classes: every label of the procedural generators plus the
common PartNet-Mobility door kinds; their text prototypes are in
``text/part_prototypes.npz``."""


def class_index(names: tuple[str, ...] | list[str], vocabulary: tuple[str, ...]) -> list[int]:
    """Index of each name in ``vocabulary``, -1 for a name not in it."""
    where = {name: k for k, name in enumerate(vocabulary)}
    return [where.get(name, -1) for name in names]
