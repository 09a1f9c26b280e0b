"""The failure atlas: synthetic predictions of the example cabinet whose classes are known."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from assetio import ArticulatedObject, Joint, JointType, Link, examples
from assetio.transforms import make_transform
from objectrec.eval import POINT_LABELS_KEY, EvalConfig, ObjectResult, evaluate_object, observe
from objectrec.eval.atlas import AXIS_TOL, PIVOT_TOL, SMALL_SHARE, atlas_object, write_atlas
from objectrec.eval.cli import main

FAST = EvalConfig(points=1500, n_states=2, surface_samples=6000)
MOVABLE = ("door_left_hinge", "door_right_hinge", "drawer_0_slide", "drawer_1_slide")


@pytest.fixture(scope="module")
def sample():
    return observe(examples.cabinet(), n_points=3000, seed=1)


def _labelled(obj: ArticulatedObject, labels: np.ndarray, sample) -> ArticulatedObject:
    """``obj`` labelling the sample's points itself (index into ``obj.links``)."""
    return replace(obj, metadata={POINT_LABELS_KEY: {"points": sample.points, "labels": labels}})


def _atlas(pred, sample):
    metrics = evaluate_object(pred, sample.gt, sample.points, sample.labels, FAST)
    return metrics, atlas_object(pred, sample.gt, sample.points, sample.labels, metrics, FAST)


def _outcomes(atlas) -> dict[str, str]:
    return {t.name: t.outcome for t in atlas.true_parts}


def _share(sample, link: str) -> float:
    index = [lk.name for lk in sample.gt.links].index(link)
    return float(np.mean(sample.labels == index))


def _with_joint(obj: ArticulatedObject, name: str, **changes) -> ArticulatedObject:
    joints = tuple(replace(j, **changes) if j.name == name else j for j in obj.joints)
    return replace(obj, joints=joints)


def test_a_perfect_prediction_finds_every_part(sample):
    _, atlas = _atlas(_labelled(sample.gt, sample.labels, sample), sample)
    assert _outcomes(atlas) == dict.fromkeys(MOVABLE, "found")
    assert all(t.flags == () and t.pieces == (t.pred_part,) for t in atlas.true_parts)
    assert {p.outcome for p in atlas.pred_parts} == {"matched"}
    assert sum(p.share for p in atlas.pred_parts) == pytest.approx(1.0)


def test_a_dropped_part_is_missed_with_its_share_of_the_surface(sample):
    gt = sample.gt
    pred = replace(
        gt,
        links=tuple(lk for lk in gt.links if lk.name != "door_left"),
        joints=tuple(j for j in gt.joints if j.child != "door_left"),
    )
    _, atlas = _atlas(pred, sample)
    assert _outcomes(atlas) == {**dict.fromkeys(MOVABLE, "found"), "door_left_hinge": "missed"}
    door = next(t for t in atlas.true_parts if t.name == "door_left_hinge")
    assert door.share == pytest.approx(_share(sample, "door_left"))
    assert (door.pred_part, door.pred_type, door.flags) == (None, "missed", ("missed",))
    assert 0.0 < door.share < 0.1


def test_a_flipped_type_is_a_wrong_type(sample):
    pred = _with_joint(sample.gt, "door_left_hinge", type=JointType.PRISMATIC)
    _, atlas = _atlas(_labelled(pred, sample.labels, sample), sample)
    assert _outcomes(atlas) == {**dict.fromkeys(MOVABLE, "found"), "door_left_hinge": "wrong_type"}
    door = next(t for t in atlas.true_parts if t.name == "door_left_hinge")
    # a hinge predicted as a slide has no pivot: the eval's penalty, so a wrong pivot too
    assert door.flags == ("wrong_type", "wrong_pivot") and door.axis_err == 0.0


@pytest.mark.parametrize("degrees, outcome", [(40.0, "wrong_axis"), (15.0, "found")])
def test_an_axis_off_by_more_than_the_tolerance_is_a_wrong_axis(sample, degrees, outcome):
    axis = Rotation.from_euler("x", degrees, degrees=True).apply([0.0, 0.0, -1.0])
    pred = _with_joint(sample.gt, "door_left_hinge", axis=axis)
    _, atlas = _atlas(_labelled(pred, sample.labels, sample), sample)
    door = next(t for t in atlas.true_parts if t.name == "door_left_hinge")
    assert door.axis_err == pytest.approx(math.radians(degrees))
    assert (door.axis_err > AXIS_TOL) == (outcome == "wrong_axis")
    assert door.outcome == outcome and door.pivot_err == pytest.approx(0.0, abs=1e-9)
    assert _outcomes(atlas) == {**dict.fromkeys(MOVABLE, "found"), "door_left_hinge": outcome}


@pytest.mark.parametrize("offset, outcome", [(0.1, "wrong_pivot"), (0.03, "found")])
def test_a_hinge_moved_off_its_line_is_a_wrong_pivot(sample, offset, outcome):
    joint = next(j for j in sample.gt.joints if j.name == "door_left_hinge")
    origin = joint.origin @ make_transform(translation=(0.0, -offset, 0.0))
    pred = _with_joint(sample.gt, "door_left_hinge", origin=origin)
    _, atlas = _atlas(_labelled(pred, sample.labels, sample), sample)
    door = next(t for t in atlas.true_parts if t.name == "door_left_hinge")
    # the cabinet's longest side is 1 m, so the normalised pivot error is the offset
    assert door.pivot_err == pytest.approx(offset)
    assert (door.pivot_err > PIVOT_TOL) == (outcome == "wrong_pivot")
    assert door.outcome == outcome and door.axis_err == 0.0


def _split_door(sample) -> tuple[ArticulatedObject, np.ndarray]:
    """The cabinet with its left door cut in two links on one hinge, and the points' labels."""
    gt = sample.gt
    names = [lk.name for lk in gt.links]
    door, joint = gt.link("door_left"), next(j for j in gt.joints if j.child == "door_left")
    # one cut, across the door's width at its points' median, in the door's frame
    # (its origin is a translation)
    on_door = sample.labels == names.index("door_left")
    local_x = sample.points[:, 0] - joint.origin[0, 3]
    cut = float(np.median(local_x[on_door]))
    lo, hi = door.mesh.bounds
    halves = [
        trimesh.creation.box(bounds=[lo, (cut, *hi[1:])]),
        trimesh.creation.box(bounds=[(cut, *lo[1:]), hi]),
    ]
    links = [replace(lk, mesh=halves[0]) if lk.name == "door_left" else lk for lk in gt.links]
    links.append(Link("door_left_b", halves[1], label="door"))
    joints = [*gt.joints, replace(joint, name="door_left_b_hinge", child="door_left_b")]
    pred = replace(gt, links=tuple(links), joints=tuple(joints))
    labels = np.where(on_door & (local_x >= cut), len(links) - 1, sample.labels)
    return pred, labels


def test_a_part_cut_in_two_is_split_and_its_second_piece_spurious(sample):
    pred, labels = _split_door(sample)
    assert 0.3 < np.mean(labels == len(pred.links) - 1) / _share(sample, "door_left") < 0.7
    metrics, atlas = _atlas(_labelled(pred, labels, sample), sample)
    assert _outcomes(atlas) == {**dict.fromkeys(MOVABLE, "found"), "door_left_hinge": "split"}
    door = next(t for t in atlas.true_parts if t.name == "door_left_hinge")
    assert set(door.pieces) == {"door_left_hinge", "door_left_b_hinge"}
    spurious = [p for p in atlas.pred_parts if p.outcome == "spurious"]
    assert len(spurious) == metrics.n_spurious == 1
    assert spurious[0].lies_on == "door_left_hinge" and spurious[0].match is None


def test_an_extra_predicted_part_is_spurious(sample):
    gt = sample.gt
    plinth = trimesh.creation.box((0.7, 0.4, 0.04))
    pred = replace(
        gt,
        links=(*gt.links, Link("plinth", plinth)),
        joints=(
            *gt.joints,
            Joint(
                "plinth_slide",
                JointType.PRISMATIC,
                "body",
                "plinth",
                origin=make_transform(translation=(0.0, 0.0, 0.02)),
                axis=(0.0, -1.0, 0.0),
                limits=(0.0, 0.2),
            ),
        ),
    )
    body = sample.labels == 0
    low = body & (sample.points[:, 2] < 0.1)
    assert low.any() and (body & ~low).any()
    metrics, atlas = _atlas(
        _labelled(pred, np.where(low, len(gt.links), sample.labels), sample), sample
    )
    assert _outcomes(atlas) == dict.fromkeys(MOVABLE, "found")
    extra = next(p for p in atlas.pred_parts if p.name == "plinth_slide")
    assert (extra.outcome, extra.lies_on, extra.type) == ("spurious", "<root>", "prismatic")
    assert extra.share == pytest.approx(np.mean(low)) and metrics.n_spurious == 1


def test_sheets_highlight_the_part_and_its_pieces(sample, tmp_path):
    from PIL import Image

    pred, labels = _split_door(sample)
    pred = _labelled(pred, labels, sample)
    metrics, atlas = _atlas(pred, sample)
    result = ObjectResult(
        "cabinet", "StorageFurniture", 0.0, 0.0, metrics, prediction=pred, truth=sample.gt,
        atlas=atlas,
    )  # fmt: skip
    summary = write_atlas(tmp_path, [result], size=96)
    assert summary["overall"]["split"] == 1 and summary["overall"]["spurious"] == 1
    run = json.loads((tmp_path / "atlas.json").read_text())
    assert run["sheets"] == {"split": "atlas/split.png", "spurious": "atlas/spurious.png"}
    assert sorted(p.name for p in (tmp_path / "atlas").iterdir()) == ["split.png", "spurious.png"]
    image = np.asarray(Image.open(tmp_path / "atlas" / "split.png").convert("RGB")).astype(int)
    red = (image[..., 0] > 120) & (image[..., 0] > 2 * image[..., 1]) & (image[..., 2] < 80)
    orange = (image[..., 0] > 150) & (image[..., 1] > 80) & (image[..., 2] < 60) & ~red
    assert red.sum() > 100 and orange.sum() > 100


def test_cli_atlas_agrees_with_the_metrics(tmp_path):
    out = tmp_path / "rigid"
    quick = ["--points", "1500", "--states", "2", "--obs-points", "2000"]
    assert (
        main(["-r", "rigid", "-d", "examples", "--plain", "--atlas", "-o", str(out), *quick]) == 0
    )
    run = json.loads((out / "atlas.json").read_text())
    metrics = {o["name"]: o for o in json.loads((out / "metrics.json").read_text())["objects"]}
    small = total = 0
    for obj in run["objects"]:
        scored = {p["gt_part"]: p for p in metrics[obj["name"]]["parts"]}
        for part in obj["true_parts"]:
            total += 1
            assert (part["outcome"] == "missed") == (scored[part["name"]]["pred_type"] == "missed")
            small += part["outcome"] == "missed" and part["share"] < SMALL_SHARE
        spurious = sum(p["outcome"] == "spurious" for p in obj["pred_parts"])
        assert spurious == metrics[obj["name"]]["n_spurious"]
    o = run["summary"]["overall"]
    assert (o["true"], o["missed_small"]) == (total, small) and o["found"] == 0
    assert o["small_missed_share"] == pytest.approx(small / total)
    text = (out / "atlas.md").read_text()
    assert f"{small} of {total} true movable parts" in text
    assert "| **Overall** | 3 |" in text and (out / run["sheets"]["missed"]).is_file()


def test_cli_held_out_keeps_the_held_out_variants_only(tmp_path, capsys):
    from objectrec.data.procedural import HELD_OUT_VARIANTS

    out = tmp_path / "held"
    argv = ["-r", "rigid", "-d", "procedural:test", "--per-category", "6", "--held-out"]
    quick = ["--limit", "2", "--points", "500", "--states", "2", "--obs-points", "500"]
    assert main([*argv, "-o", str(out), *quick]) == 0
    objects = json.loads((out / "metrics.json").read_text())["objects"]
    assert len(objects) == 2
    assert all(o["variant"] in HELD_OUT_VARIANTS[o["category"]] for o in objects)
    assert main(["-r", "rigid", "-d", "examples", "--held-out", "-o", str(out)]) == 2
    assert "examples: --held-out needs a procedural split or shards" in capsys.readouterr().err
