"""Shared fixtures: the test objects of the format and simulator tests."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"

# Newton compiles its kernels on first use; keep them between runs.
os.environ.setdefault("WARP_CACHE_PATH", str(REPO / ".warp_cache"))


@pytest.fixture(scope="session")
def scene_objects():
    """The placed test objects: a cabinet (2 doors, 2 drawers), a laptop, a door with a
    handle (depth 2), and a second cabinet rotated and scaled by 1.7."""
    from assetio import Pose, examples, place
    from assetio.transforms import axis_angle

    tilt = axis_angle(np.array([0.0, 0.0, 1.0]), 0.6) @ axis_angle(np.array([1.0, 0.0, 0.0]), 0.0)
    return [
        place(examples.cabinet(), Pose(translation=(0.0, 0.0, 0.0)), id="cabinet"),
        place(examples.laptop(), Pose(translation=(1.5, 0.0, 0.0)), id="laptop"),
        place(examples.door_with_handle(), Pose(translation=(-2.0, 0.0, 0.0)), id="door"),
        place(
            examples.cabinet(),
            Pose(rotation=tilt, translation=(0.5, 3.0, 0.0), scale=1.7),
            id="big_cabinet",
        ),
    ]
