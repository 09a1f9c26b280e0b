"""objectrec.eval: the paper's metrics, matching, baselines and the ``objectrec eval`` CLI."""

from __future__ import annotations

import importlib.util
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from assetio import ArticulatedObject, JointType, examples, joint_axes, link_meshes
from objectrec.data.meshers import MESHERS
from objectrec.eval import (
    POINT_LABELS_KEY,
    EvalConfig,
    FrontPanelBaseline,
    OracleBaseline,
    RigidBaseline,
    axis_error,
    chamfer_fscore,
    evaluate_dataset,
    evaluate_object,
    evaluate_sample,
    iou_matrix,
    line_distance,
    match_parts,
    motion_states,
    observe,
    open_dataset,
    worst_order,
)
from objectrec.eval.cli import main
from objectrec.eval.grid import GRID_YAWS

PARTNET_DEV = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "partnet-dev"
FAST = EvalConfig(points=3000, surface_samples=8000)


@pytest.fixture(scope="module")
def cabinet_sample():
    return observe(examples.cabinet(), n_points=3000, seed=1)


def _with_labels(obj: ArticulatedObject, sample, link_map=None) -> ArticulatedObject:
    """``obj`` carrying the sample's true point labels (remapped by ``link_map`` old -> new)."""
    labels = sample.labels if link_map is None else np.asarray(link_map)[sample.labels]
    meta = {POINT_LABELS_KEY: {"points": sample.points, "labels": labels}}
    return replace(obj, metadata=meta)


def _score(pred, sample, config=FAST):
    return evaluate_object(pred, sample.gt, sample.points, sample.labels, config)


def _kinematic(m):
    return (m.type_acc, m.axis_err, m.pivot_err, m.miou, m.n_matched, m.n_missed, m.n_spurious)


# --- identity, invariances ----------------------------------------------------


def test_identity_gives_zero_errors_and_f_one(cabinet_sample):
    m = _score(_with_labels(cabinet_sample.gt, cabinet_sample), cabinet_sample)
    assert m.cd == 0.0 and m.fscore == 1.0
    assert m.type_acc == 1.0 and m.axis_err == 0.0 and m.pivot_err == 0.0 and m.miou == 1.0
    assert (m.n_gt_parts, m.n_pred_parts, m.n_missed, m.n_spurious) == (5, 5, 0, 0)
    assert len(m.cd_states) == 6


def test_identity_without_labels_uses_nearest_surface(cabinet_sample):
    m = _score(cabinet_sample.gt, cabinet_sample)
    assert m.type_acc == 1.0 and m.axis_err == 0.0 and m.pivot_err == 0.0
    assert m.miou > 0.97


def _flip(obj: ArticulatedObject, names) -> ArticulatedObject:
    joints = []
    for j in obj.joints:
        if j.name in names:
            limits = None if j.limits is None else (-j.limits[1], -j.limits[0])
            j = replace(j, axis=-j.axis, limits=limits)
        joints.append(j)
    return replace(obj, joints=tuple(joints))


@settings(max_examples=8, deadline=None)
@given(st.sets(st.sampled_from([j.name for j in examples.cabinet().joints])))
def test_flipping_axis_signs_changes_nothing(cabinet_sample, names):
    # the same physical joint: axis and limits negated; every state is the same pose
    base = _score(_with_labels(cabinet_sample.gt, cabinet_sample), cabinet_sample)
    flipped = _flip(cabinet_sample.gt, names)
    m = _score(_with_labels(flipped, cabinet_sample), cabinet_sample)
    assert _kinematic(m) == _kinematic(base)
    assert m.axis_err_matched == 0.0 and m.pivot_err_matched == 0.0
    assert m.cd_states == pytest.approx(base.cd_states, abs=1e-12)
    assert m.fscore_states == base.fscore_states == (1.0,) * 6


def test_flipping_the_axis_of_a_wrong_prediction_changes_nothing(cabinet_sample):
    # a prediction with the left door hinged 0.3 m off and its range halved, scored as
    # given and with every axis and range negated: the same joints, the same scores
    gt = cabinet_sample.gt
    joints = tuple(
        replace(
            j,
            origin=j.origin + np.pad([[0.3], [0], [0]], ((0, 1), (3, 0))),
            limits=(j.limits[0], j.limits[1] / 2),
        )
        if j.name == "door_left_hinge"
        else j
        for j in gt.joints
    )
    pred = _with_labels(replace(gt, joints=joints), cabinet_sample)
    flipped = _with_labels(_flip(pred, [j.name for j in joints]), cabinet_sample)
    a, b = _score(pred, cabinet_sample), _score(flipped, cabinet_sample)
    assert a.cd > 5e-4 and a.fscore < 1.0
    assert _kinematic(a) == _kinematic(b)
    assert (b.cd, b.fscore) == pytest.approx((a.cd, a.fscore), abs=1e-9)


@settings(max_examples=6, deadline=None)
@given(st.permutations(range(5)), st.randoms(use_true_random=False))
def test_permuting_parts_changes_nothing(cabinet_sample, order, rnd):
    gt = cabinet_sample.gt
    links = tuple(gt.links[i] for i in order)
    joints = list(gt.joints)
    rnd.shuffle(joints)
    new_index = {old: new for new, old in enumerate(order)}
    link_map = [new_index[i] for i in range(len(gt.links))]
    permuted = _with_labels(
        replace(gt, links=links, joints=tuple(joints)), cabinet_sample, link_map
    )
    m = _score(permuted, cabinet_sample)
    assert _kinematic(m) == (1.0, 0.0, 0.0, 1.0, 5, 0, 0)
    assert (m.cd, m.fscore) == (0.0, 1.0)


# --- joint errors, by hand ------------------------------------------------------


@given(st.floats(0.0, math.pi), st.floats(0.0, 2 * math.pi))
def test_known_rotation_of_an_axis_gives_that_angle(theta, phi):
    a_g = np.array([0.0, 0.0, 1.0])
    perp = np.array([math.cos(phi), math.sin(phi), 0.0])
    a_p = math.cos(theta) * a_g + math.sin(theta) * perp
    assert axis_error(a_p, a_g) == pytest.approx(min(theta, math.pi - theta), abs=1e-6)
    assert axis_error(-a_p, a_g) == pytest.approx(axis_error(a_p, a_g), abs=1e-12)


def test_rotated_hinge_axis_is_scored_by_its_angle(cabinet_sample):
    theta = 0.3
    joints = tuple(
        replace(j, axis=(math.sin(theta), 0.0, math.cos(theta) * j.axis[2]))
        if j.name == "door_left_hinge"
        else j
        for j in cabinet_sample.gt.joints
    )
    pred = _with_labels(replace(cabinet_sample.gt, joints=joints), cabinet_sample)
    m = _score(pred, cabinet_sample)
    door = next(p for p in m.parts if p.gt_part == "door_left_hinge")
    assert door.axis_err == pytest.approx(theta, abs=1e-9)
    assert m.axis_err == pytest.approx(theta / 4, abs=1e-9)  # 4 movable parts
    assert door.pivot_err == pytest.approx(0.0, abs=1e-9)  # the lines still meet at the pivot


def test_pivot_parallel_lines_use_point_to_line_distance():
    z = [0.0, 0.0, 1.0]
    assert line_distance([1.0, 0.0, 0.0], z, [0.0, 0.0, 0.0], z) == pytest.approx(1.0)
    # sliding the pivot along its axis, or flipping the axis, changes nothing
    assert line_distance([0.6, 0.8, 7.0], [0, 0, -1], [0.0, 0.0, -2.0], z) == pytest.approx(1.0)
    assert line_distance([0.0, 0.0, 3.0], z, [0.0, 0.0, 0.0], z) == 0.0


def test_pivot_skew_lines_worked_by_hand():
    # L_g: x = 3, y = 0 (along z); L_p: x = 0, z = 5 (along y). Common normal is x: distance 3.
    assert line_distance([0.0, 0.0, 5.0], [0, 1, 0], [3.0, 0.0, 0.0], [0, 0, 1]) == pytest.approx(3)
    # the x axis and the line through (0, 0, 2) along (1, 1, 0): distance 2 (z offset)
    assert line_distance([0, 0, 2.0], [1, 1, 0], [5.0, 0, 0], [1, 0, 0]) == pytest.approx(2.0)
    # intersecting lines: 0
    assert line_distance([1.0, 1.0, 0.0], [1, 1, 0], [0, 0, 0], [0, 1, 0]) == pytest.approx(0.0)


def test_pivot_error_is_in_normalised_units(cabinet_sample):
    shift = 0.1  # metres, along x: perpendicular to the vertical hinge
    joints = tuple(
        replace(j, origin=j.origin + np.pad([[shift], [0], [0]], ((0, 1), (3, 0))))
        if j.name == "door_right_hinge"
        else j
        for j in cabinet_sample.gt.joints
    )
    m = _score(
        _with_labels(replace(cabinet_sample.gt, joints=joints), cabinet_sample), cabinet_sample
    )
    door = next(p for p in m.parts if p.gt_part == "door_right_hinge")
    assert door.pivot_err == pytest.approx(shift / 1.0)  # the cabinet's longest side is 1 m
    assert m.pivot_err == pytest.approx(shift / 2)


# --- matching, missing parts ---------------------------------------------------


@given(st.permutations(range(4)), st.integers(0, 2**32 - 1))
def test_matching_recovers_a_relabelling(perm, seed):
    gt = np.random.default_rng(seed).integers(0, 4, 200)
    gt[:4] = range(4)  # every part present
    pred = np.asarray(perm)[gt]
    m = match_parts(iou_matrix(gt, pred, 4, 4))
    assert m.pairs == tuple((g, perm[g]) for g in range(4))
    assert m.missed == () and m.spurious == ()


def test_matching_empty_and_disjoint():
    m = match_parts(np.zeros((0, 3)))
    assert m.pairs == () and m.spurious == (0, 1, 2)
    m = match_parts(iou_matrix(np.array([0, 0]), np.array([-1, -1]), 1, 1))
    assert m.pairs == () and m.missed == (0,) and m.spurious == (0,)


def test_missing_part_lowers_accuracy_and_is_counted(cabinet_sample):
    gt = cabinet_sample.gt
    pred = replace(
        gt,
        links=tuple(lk for lk in gt.links if lk.name != "door_left"),
        joints=tuple(j for j in gt.joints if j.child != "door_left"),
    )
    m = _score(pred, cabinet_sample)
    assert (m.n_gt_parts, m.n_pred_parts, m.n_matched, m.n_missed, m.n_spurious) == (5, 4, 4, 1, 0)
    assert m.type_acc == pytest.approx(4 / 5)
    assert m.axis_err == pytest.approx((math.pi / 2) / 4)
    assert m.pivot_err == pytest.approx(1.0 / 2)  # one of two hinges missed: penalty 1
    door = next(p for p in m.parts if p.gt_part == "door_left_hinge")
    assert (door.pred_type, door.iou) == ("missed", 0.0)
    assert m.axis_err_matched == 0.0


def test_rigid_baseline_scores_one_fixed_part(cabinet_sample):
    r = evaluate_sample(RigidBaseline(), cabinet_sample, FAST)
    m = r.metrics
    assert (m.n_pred_parts, m.n_matched, m.n_missed) == (1, 1, 4)
    assert m.type_acc == pytest.approx(1 / 5)  # the body, fixed, matched by the root
    assert m.axis_err == pytest.approx(math.pi / 2) and m.pivot_err == 1.0
    assert m.cd_states[0] == pytest.approx(0.0, abs=1e-3) and m.cd > m.cd_states[0]


def test_motion_states_span_each_range():
    laptop = examples.laptop()  # lid_hinge: axis -x, limits (0, 2.1)
    hinge = laptop.joints[0]
    states = motion_states(laptop)
    assert [s["lid_hinge"] for s in states] == pytest.approx(np.linspace(0.0, 2.1, 6))

    def along(**changes):
        obj = replace(laptop, joints=(replace(hinge, **changes),))
        return [s["lid_hinge"] for s in motion_states(obj)]

    # from the limit nearer the rest state to the other one
    assert along(limits=(-2.1, 0.0)) == pytest.approx(np.linspace(0.0, -2.1, 6))
    assert along(limits=(-0.5, 1.5)) == pytest.approx(np.linspace(-0.5, 1.5, 6))
    assert along(limits=(-1.5, 0.5)) == pytest.approx(np.linspace(0.5, -1.5, 6))
    # a range centred on rest, and a continuous joint: positive about the canonical +x
    assert along(limits=(-1.0, 1.0)) == pytest.approx(np.linspace(1.0, -1.0, 6))
    assert along(limits=(-1.0, 1.0), axis=(1.0, 0.0, 0.0)) == pytest.approx(
        np.linspace(-1.0, 1.0, 6)
    )
    # nearly centred ranges of the same joint travel the same way as the centred one
    assert along(limits=(-1.21, 1.19)) == pytest.approx(np.linspace(1.19, -1.21, 6))
    assert along(limits=(-1.19, 1.21)) == pytest.approx(np.linspace(1.21, -1.19, 6))
    assert along(limits=(-1.1, 2.1)) == pytest.approx(np.linspace(2.1, -1.1, 6))
    assert along(limits=(-1.0, 2.1)) == pytest.approx(np.linspace(-1.0, 2.1, 6))
    turn = [2 * math.pi * k / 6 for k in range(6)]
    assert along(type=JointType.CONTINUOUS, limits=None) == pytest.approx([-t for t in turn])
    assert along(type=JointType.CONTINUOUS, limits=None, axis=(1.0, 0.0, 0.0)) == pytest.approx(
        turn
    )


def test_chamfer_and_fscore_by_hand():
    p = np.random.default_rng(0).random((500, 3))
    assert chamfer_fscore(p, p) == (0.0, 1.0)
    # every point 0.1 from the other set: CD = (0.1^2 + 0.1^2) / 2, none within tau
    cd, f = chamfer_fscore(np.zeros((4, 3)), np.array([[0.0, 0.0, 0.1]]))
    assert cd == pytest.approx(0.01) and f == 0.0
    # one point of two 0.2 away: precision 1/2, recall 1; CD = (0.2^2 / 2 + 0) / 2
    cd, f = chamfer_fscore(np.array([[0.0, 0, 0], [0.2, 0, 0]]), np.zeros((1, 3)))
    assert cd == pytest.approx(0.01) and f == pytest.approx(2 * 0.5 / 1.5)


def test_results_are_deterministic(cabinet_sample):
    a = evaluate_sample(RigidBaseline(), cabinet_sample, FAST).metrics.as_dict()
    b = evaluate_sample(RigidBaseline(), cabinet_sample, FAST).metrics.as_dict()
    assert a == b
    again = observe(examples.cabinet(), n_points=3000, seed=1)
    assert np.array_equal(again.points, cabinet_sample.points)


def test_oracle_needs_the_truth(cabinet_sample):
    from objectrec import ReconstructionError

    with pytest.raises(ReconstructionError, match="oracle: needs ground_truth="):
        OracleBaseline().reconstruct(cabinet_sample.mesh)


# --- the CLI ------------------------------------------------------------------

_FILES = ("metrics.json", "table.md", "objects.csv", "categories.png", "errors.png")
_QUICK = ["--points", "2000", "--states", "3", "--obs-points", "2000"]


@pytest.mark.parametrize("name", ["rigid", "oracle"])
def test_cli_writes_every_file(tmp_path, name):
    out = tmp_path / name
    rc = main(["-r", name, "-d", "examples", "--plain", "-o", str(out), *_QUICK])
    assert rc == 0
    for f in _FILES:
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    overall = json.loads((out / "metrics.json").read_text())["summary"]["overall"]
    assert overall["objects"] == 3 and overall["failed"] == 0
    if name == "oracle":
        assert (overall["cd"], overall["fscore"], overall["type_acc"]) == (0.0, 1.0, 1.0)
        assert (overall["axis_err"], overall["pivot_err"], overall["miou"]) == (0.0, 0.0, 1.0)
    else:
        assert overall["type_acc"] < 0.5 and overall["axis_err"] == pytest.approx(math.pi / 2)
    table = (out / "table.md").read_text()
    assert "| **Overall** | 3 |" in table and "StorageFurniture" in table
    assert len((out / "objects.csv").read_text().splitlines()) == 4


def test_cli_workers_and_fused_observation_agree(tmp_path):
    runs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        argv = ["-r", "rigid", "-d", "examples", "--limit", "2", "-o", str(out), *_QUICK]
        assert main([*argv, "--workers", str(workers)]) == 0
        objects = json.loads((out / "metrics.json").read_text())["objects"]
        runs.append([{k: v for k, v in o.items() if "seconds" not in k} for o in objects])
    assert runs[0] == runs[1]


def test_cli_rejects_unknown_names(tmp_path, capsys):
    assert main(["-r", "nope", "-d", "examples", "-o", str(tmp_path)]) == 2
    assert "unknown reconstructor 'nope'" in capsys.readouterr().err
    assert main(["-r", "rigid", "-d", str(tmp_path / "none"), "-o", str(tmp_path)]) == 2


@pytest.mark.skipif(
    importlib.util.find_spec("objectrec.data.procedural") is None
    or importlib.util.find_spec("objectrec.data.shards") is None,
    reason="procedural generators or shards not there yet",
)
def test_cli_on_a_tiny_procedural_split(tmp_path):
    overall = {}
    for name in ("oracle", "rigid"):
        out = tmp_path / name
        argv = ["-r", name, "-d", "procedural:test", "--per-category", "1", "--limit", "2"]
        assert main([*argv, "-o", str(out), *_QUICK]) == 0
        run = json.loads((out / "metrics.json").read_text())
        overall[name] = run["summary"]["overall"]
    _check_oracle_beats_rigid(overall["oracle"], overall["rigid"], objects=2)
    # each object carries its variant, the one its name gives
    assert [o["variant"] for o in run["objects"]] == ["drawer_chest", "apron"]
    assert run["objects"][0]["name"] == "StorageFurniture_drawer_chest_2000000"


@pytest.mark.skipif(
    importlib.util.find_spec("objectrec.data.procedural") is None
    or importlib.util.find_spec("objectrec.data.shards") is None,
    reason="procedural generators or shards not there yet",
)
def test_cli_draws_the_worst_cases(tmp_path):
    from PIL import Image

    from assetio.render import BACKGROUND
    from objectrec.eval.worst import CAPTION_HEIGHT

    out, size = tmp_path / "rigid", 256
    argv = ["-r", "rigid", "-d", "procedural:test", "--per-category", "1", "--limit", "3"]
    assert main([*argv, "--worst", "2", "-o", str(out), *_QUICK]) == 0
    run = json.loads((out / "metrics.json").read_text())
    worst = run["worst"]
    assert [w["rank"] for w in worst] == [1, 2]
    # the two lowest F-scores of the run, worst first, each named after its object
    scores = sorted((o["fscore"], o["name"], o["category"]) for o in run["objects"])[:2]
    assert [(w["fscore"], w["name"], w["category"]) for w in worst] == scores
    pngs = sorted((out / "worst").glob("*.png"))
    assert [f"worst/{p.name}" for p in pngs] == [w["image"] for w in worst]
    for w, png in zip(worst, pngs, strict=True):
        assert png.name == f"{w['rank']}_{w['category']}_{w['name']}.png"
        image = np.asarray(Image.open(png).convert("RGB"))
        assert image.shape == (2 * size + CAPTION_HEIGHT, 2 * size, 3)
        grid = image[CAPTION_HEIGHT:]
        # views: [row 0 rest | row 1 open][column 0 prediction | column 1 truth]; the
        # first row and column of the lower and right views are the white dividing lines
        view = {
            (r, c): grid[r * size + 1 : (r + 1) * size, c * size + 1 : (c + 1) * size]
            for r in (0, 1)
            for c in (0, 1)
        }
        seen = {
            k: (v != np.round(np.multiply(BACKGROUND, 255))).any(axis=2) for k, v in view.items()
        }
        assert all(s.mean() > 0.05 for s in seen.values())  # every view shows its object
        assert (view[0, 0] == view[1, 0]).all()  # rigid: open is rest
        assert (seen[0, 1] != seen[1, 1]).mean() > 0.01  # the truth's parts moved
        assert (seen[1, 0] != seen[1, 1]).mean() > 0.01  # so the open row differs


def test_shards_sampled_at_creases_are_scored_on_points_drawn_by_area(tmp_path):
    """Scoring points ignore the shards' crease share (the reconstructor samples its own)."""
    from objectrec.data.observation import ObservationConfig
    from objectrec.data.shards import DatasetSpec, write_shards

    loaded = []
    for share in (0.0, 0.5):
        obs = ObservationConfig(resolution=24, points=64, crease_share=share)
        root = tmp_path / f"share{share}"
        write_shards(DatasetSpec("val", ("Laptop",), 1, observation=obs), root)
        loaded.append(open_dataset(f"shards:{root}", points=400).load(0))
    np.testing.assert_array_equal(loaded[0].points, loaded[1].points)
    np.testing.assert_array_equal(loaded[0].labels, loaded[1].labels)


@pytest.mark.parametrize("workers", [1, 2])
def test_only_the_worst_results_keep_their_objects(workers):
    dataset = open_dataset("examples", mesher="plain", points=2000)
    results = evaluate_dataset(RigidBaseline(), dataset, config=FAST, workers=workers, keep_worst=2)
    kept = [i for i, r in enumerate(results) if r.prediction is not None]
    assert kept == sorted(sorted(range(3), key=lambda i: worst_order(results[i].metrics, i))[:2])
    for i in kept:
        assert results[i].prediction.name == "rigid" and results[i].truth.name == results[i].name
    assert all(r.truth is None for i, r in enumerate(results) if i not in kept)
    assert all(
        r.prediction is None for r in evaluate_dataset(RigidBaseline(), dataset, config=FAST)
    )


def _check_oracle_beats_rigid(oracle: dict, rigid: dict, objects: int) -> None:
    for o in (oracle, rigid):
        assert o["objects"] == objects and o["failed"] == 0
    assert (oracle["cd"], oracle["fscore"], oracle["type_acc"]) == (0.0, 1.0, 1.0)
    assert (oracle["axis_err"], oracle["miou"]) == (0.0, 1.0)
    # pivot error is None (JSON null) when no object has a revolute/continuous part
    assert (oracle["pivot_err"], rigid["pivot_err"]) in ((0.0, 1.0), (None, None))
    assert oracle["n_missed"] == oracle["n_spurious"] == 0
    assert rigid["cd"] > 0 and rigid["fscore"] < 1 and rigid["type_acc"] < 1
    assert rigid["axis_err"] == pytest.approx(math.pi / 2) and rigid["miou"] < 1
    assert rigid["n_pred_parts"] == rigid["n_matched"] == objects
    assert rigid["n_missed"] == oracle["n_gt_parts"] - objects


@pytest.mark.skipif(
    not PARTNET_DEV.is_dir() or importlib.util.find_spec("objectrec.data.partnet") is None,
    reason="PartNet-dev data or the PartNet-Mobility loader not there",
)
def test_cli_on_partnet_dev_subset(tmp_path):
    subset = tmp_path / "partnet"
    subset.mkdir()
    for name in ("Door_9128", "StorageFurniture_45001"):
        (subset / name).symlink_to(PARTNET_DEV / name)
    overall = {}
    for name in ("oracle", "rigid"):
        out = tmp_path / name
        assert main(["-r", name, "-d", f"partnet:{subset}", "-o", str(out), *_QUICK]) == 0
        overall[name] = json.loads((out / "metrics.json").read_text())["summary"]["overall"]
        assert "| Door | 1 |" in (out / "table.md").read_text()
    _check_oracle_beats_rigid(overall["oracle"], overall["rigid"], objects=2)
    assert overall["oracle"]["pivot_err"] == 0.0  # two doors with revolute hinges


# --- plugging in a reconstructor ----------------------------------------------


class _Shrunk:
    """A test reconstructor: the truth, every movable range scaled by ``factor``."""

    needs_ground_truth = True

    def __init__(self, factor: float = 1.0):
        self.factor = factor
        self.name = f"shrunk-{factor}"

    def reconstruct(self, mesh, *, category=None, ground_truth=None):
        gt = ground_truth.gt
        joints = tuple(
            replace(j, limits=(j.limits[0] * self.factor, j.limits[1] * self.factor))
            if j.limits is not None
            else j
            for j in gt.joints
        )
        return replace(gt, joints=joints)


def test_a_registered_reconstructor_runs_with_options(tmp_path):
    from objectrec.eval import available, create, register

    register("test-shrunk", _Shrunk)
    assert "test-shrunk" in available() and create("test-shrunk", factor=0.5).factor == 0.5
    runs = {}
    for factor in ("1.0", "0.5"):
        out = tmp_path / factor
        argv = ["-r", "test-shrunk", "-O", f"factor={factor}", "-d", "examples", "--limit", "1"]
        assert main([*argv, "--plain", "-o", str(out), *_QUICK]) == 0
        runs[factor] = json.loads((out / "metrics.json").read_text())
    assert runs["0.5"]["reconstructor"] == "shrunk-0.5"
    assert runs["0.5"]["reconstructor_options"] == {"factor": 0.5}
    full, half = runs["1.0"]["summary"]["overall"], runs["0.5"]["summary"]["overall"]
    # right joints, half the range: the same kinematic scores, worse geometry
    for key in ("type_acc", "axis_err", "pivot_err", "miou"):
        assert half[key] == full[key], key
    assert (full["type_acc"], full["axis_err"], full["pivot_err"]) == (1.0, 0.0, 0.0)
    assert full["cd"] < 1e-9 < half["cd"] and full["fscore"] == 1.0 > half["fscore"]


def test_bad_reconstructor_options_are_reported(tmp_path, capsys):
    """The registry's errors (tests/objectrec/test_registry.py) are exit 2, with the message."""
    argv = ["-d", "examples", "-o", str(tmp_path)]
    assert main(["-r", "rigid", "-O", "nokey", *argv]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err
    assert main(["-r", "rigid", "-O", "nonsense=1", *argv]) == 2
    assert "reconstructor 'rigid': unknown option 'nonsense'" in capsys.readouterr().err
    assert main(["-r", "nope", *argv]) == 2
    assert "unknown reconstructor 'nope'" in capsys.readouterr().err


def test_type_accuracy_over_matched_parts(cabinet_sample):
    # the left door predicted prismatic, the right door missing: of 5 true parts 3 are
    # right (root, two drawers); of the 4 matched, 3
    gt = cabinet_sample.gt
    joints = tuple(
        replace(j, type=JointType.PRISMATIC, limits=(0.0, 0.2))
        if j.name == "door_left_hinge"
        else j
        for j in gt.joints
        if j.child != "door_right"
    )
    links = tuple(lk for lk in gt.links if lk.name != "door_right")
    m = _score(replace(gt, links=links, joints=joints), cabinet_sample)
    assert (m.n_matched, m.n_missed) == (4, 1)
    assert m.type_acc == pytest.approx(3 / 5) and m.type_acc_matched == pytest.approx(3 / 4)
    left = next(p for p in m.parts if p.gt_part == "door_left_hinge")
    assert (left.pred_type, left.axis_err, left.pivot_err) == ("prismatic", 0.0, 1.0)


def test_summary_averages_objects_and_adds_the_papers_seven_classes(cabinet_sample):
    from objectrec.eval.report import summarize, table_markdown

    laptop = observe(examples.laptop(), n_points=2000, seed=2)
    results = [evaluate_sample(RigidBaseline(), s, FAST) for s in (cabinet_sample, laptop)]
    summary = summarize(results)
    seven, overall = summary["subsets"]["7 classes"], summary["overall"]
    assert seven["objects"] == 1 and seven["cd"] == results[0].metrics.cd  # the cabinet
    assert overall["cd"] == pytest.approx((results[0].metrics.cd + results[1].metrics.cd) / 2)
    assert overall["type_acc"] == pytest.approx((1 / 5 + 1 / 2) / 2)  # per object, then mean
    assert overall["n_missed"] == 4 + 1
    table = table_markdown(summary).splitlines()
    first = [line.split(" | ")[0] for line in table[: table.index("")]]
    assert first[2:] == ["| Laptop", "| StorageFurniture", "| *7 classes*", "| **Overall**"]
    assert summary["confusion"]["matrix"][1] == [0, 0, 0, 0, 3]  # three hinges, all missed


def test_seen_and_held_out_variants_get_their_own_rows(cabinet_sample):
    from objectrec.eval.report import summarize, table_markdown

    result = evaluate_sample(RigidBaseline(), cabinet_sample, FAST)
    assert result.variant is None  # a hand-built example has no variant
    wide, tall = replace(result, variant="wide"), replace(result, variant="tall", name="b")
    held_out = {"StorageFurniture": ("tall",)}
    subsets = summarize([wide, tall], held_out)["subsets"]
    assert subsets["seen variants"]["objects"] == subsets["held-out variants"]["objects"] == 1
    assert "| *held-out variants* | 1 |" in table_markdown(summarize([wide, tall], held_out))
    # rows only when the run holds both
    assert "seen variants" not in summarize([wide], held_out)["subsets"]
    assert "seen variants" not in summarize([wide, tall])["subsets"]


def test_parts_by_label_count_what_was_found(cabinet_sample):
    from objectrec.eval.report import summarize, table_markdown

    gt = cabinet_sample.gt  # the right door predicted missing, everything else exact
    joints = tuple(j for j in gt.joints if j.child != "door_right")
    links = tuple(lk for lk in gt.links if lk.name != "door_right")
    pred = replace(gt, links=links, joints=joints)
    exact = _score(pred, cabinet_sample)
    assert {p.gt_part: p.gt_label for p in exact.parts}["door_left_hinge"] == "door"
    result = evaluate_sample(RigidBaseline(), cabinet_sample, FAST)
    labels = summarize([result])["labels"]
    assert list(labels) == ["body", "door", "drawer"]
    assert (labels["door"]["true"], labels["door"]["found"], labels["door"]["miou"]) == (2, 0, 0.0)
    assert labels["body"]["recall"] == 1.0 and labels["body"]["type_acc_matched"] == 1.0
    assert "| drawer | 2 | 0 | 0.0 | 0.000 | – |" in table_markdown(summarize([result]))
    doors = [p for p in exact.parts if p.gt_label == "door"]
    assert [p.pred_type for p in doors].count("missed") == 1


def _open_box_with_panel() -> trimesh.Trimesh:
    """A 0.6 x 0.6 x 0.8 box open at the front (-Y), closed by a 0.56 x 0.7 panel."""
    body = trimesh.creation.box((0.6, 0.6, 0.8))
    body.update_faces(body.face_normals[:, 1] > -0.9)
    panel = trimesh.creation.box((0.56, 0.02, 0.7))
    panel.apply_translation((0.0, -0.31, 0.0))
    return trimesh.util.concatenate([body, panel])


@pytest.mark.parametrize(
    ("category", "axis", "pivot_z"),
    [(None, (0.0, 0.0, 1.0), 0.0), ("Oven", (1.0, 0.0, 0.0), -0.35)],
)
def test_front_panels_hinges_a_panel_by_its_category(category, axis, pivot_z):
    pred = FrontPanelBaseline().reconstruct(_open_box_with_panel(), category=category)
    assert [j.type for j in pred.joints] == [JointType.REVOLUTE]
    pivot, direction = joint_axes(pred)[pred.joints[0].name]
    assert axis_error(direction, axis) == pytest.approx(0.0, abs=1e-9)
    assert pivot[2] == pytest.approx(pivot_z) and pivot[1] == pytest.approx(-0.32)
    # opening moves the panel out of the box (towards -Y)
    panel = link_meshes(pred, motion_states(pred)[-1])[pred.joints[0].child]
    assert panel.bounds[0][1] < -0.32 - 0.2


# --- meshers, yaw and the robustness grid --------------------------------------


def test_cli_grid_writes_every_mesher_at_every_yaw(tmp_path):
    out = tmp_path / "grid"
    argv = ["-r", "oracle", "-d", "examples", "--limit", "1", "--grid", "-o", str(out)]
    assert main([*argv, *_QUICK]) == 0
    table = (out / "robustness.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| ") and "mesher" not in line]
    assert len(rows) == 5 * 4
    cells = {tuple(row.split(" | ")[:2]) for row in rows}
    assert cells == {(f"| {m}", y) for m in MESHERS for y in ("0", "90", "180", "270")}
    # the oracle is perfect in every cell: F 1, type 100 %, axis 0, pivot 0, mIoU 1, none missed
    assert all(
        row.split(" | ")[2:8] == ["1.000", "100.0", "0.000", "0.000", "1.000", "0 / 0"]
        for row in rows
    )
    assert "Spread between best and worst cell: type 0.0 points, axis 0.000 rad" in table
    cells = json.loads((out / "robustness.json").read_text())["cells"]
    assert [(c["mesher"], c["yaw"]) for c in cells] == [(m, y) for m in MESHERS for y in GRID_YAWS]
    assert (out / "robustness.png").stat().st_size > 0
    run = json.loads((out / "mc_yaw90" / "metrics.json").read_text())
    assert (run["observation"], run["yaw"]) == ("mc", 90.0)


def test_cli_mesher_and_yaw_reach_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["-r", "rigid", "-d", "examples", "--limit", "1", "-o", str(out), *_QUICK]
    assert main([*argv, "--mesher", "coarse", "--yaw", "random"]) == 0
    run = json.loads((out / "metrics.json").read_text())
    assert (run["observation"], run["yaw"]) == ("coarse", "random")
    assert main([*argv, "--plain", "--mesher", "mc"]) == 2
    assert "--plain and --mesher mc disagree" in capsys.readouterr().err
    assert main([*argv, "--grid", "--yaw", "90"]) == 2
    assert "--grid runs every mesher and yaw" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*argv, "--yaw", "north"])
    assert "yaw 'north': expected degrees or 'random'" in capsys.readouterr().err


def test_random_yaw_is_seeded_per_object():
    dataset = open_dataset("examples", mesher="plain", yaw="random", points=200)
    first, again = dataset.load(0), dataset.load(0)
    np.testing.assert_array_equal(first.points, again.points)
    upright = open_dataset("examples", mesher="plain", points=200).load(0)
    # turned about +Z: the heights are the same, the footprint is not
    np.testing.assert_allclose(np.ptp(first.points[:, 2]), np.ptp(upright.points[:, 2]), atol=0.02)
    assert not np.allclose(
        np.ptp(first.points[:, :2], axis=0), np.ptp(upright.points[:, :2], axis=0), atol=0.02
    )
