"""build_scenes: a local process pool and a Dask cluster on 127.0.0.1, one bad scene reported."""

from __future__ import annotations

import json

import pytest

from assetio.collision import CollisionConfig
from scenekit import BuildOptions
from scenekit.batch import build_scenes

from .conftest import write_scene

RIGID = BuildOptions(
    reconstructor="rigid", collision=CollisionConfig(method="hull"), formats=("usd",)
)


@pytest.fixture
def scenes(tmp_path):
    good = [write_scene(tmp_path / f"s{k}") for k in range(2)]
    bad = write_scene(tmp_path / "bad")
    data = json.loads(open(bad).read())
    data["objects"][0]["pose"]["scale"] = -1
    open(bad, "w").write(json.dumps(data))
    return [good[0], bad, good[1]]


def _check(results, tmp_path):
    assert [r.ok for r in results] == [True, False, True]
    assert "objects[0].pose.scale" in results[1].error
    assert results[1].report is None
    for r in (results[0], results[2]):
        assert (tmp_path / "out" / r.out.split("/")[-1] / "scene.usda").is_file()
        assert [o.status for o in r.report.objects] == ["rigid"] * 3
    assert not (tmp_path / "out" / "bad").exists()


def test_local_process_pool(scenes, tmp_path):
    done = []
    results = build_scenes(
        scenes, tmp_path / "out", workers=2, options=RIGID, on_done=lambda r: done.append(r.scene)
    )
    _check(results, tmp_path)
    assert sorted(done) == sorted(scenes)


def test_dask_local_cluster(scenes, tmp_path):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            host="127.0.0.1", n_workers=2, threads_per_worker=1, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        results = build_scenes(
            scenes, tmp_path / "out", executor=client.get_executor(), options=RIGID
        )
    _check(results, tmp_path)


def test_output_folders_must_be_distinct(tmp_path):
    with pytest.raises(ValueError, match="outs: 1 paths for 2 scenes"):
        build_scenes(["a/scene.json", "b/scene.json"], outs=["x"])
