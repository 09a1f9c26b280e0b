"""objectrec.proposals: knobs and buttons found on the surface alone, merged into a result."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from assetio import ArticulatedObject, Joint, JointType, Link, forward_kinematics, link_meshes
from objectrec.data.observation import fuse
from objectrec.data.procedural.appliances import control_knob
from objectrec.data.procedural.parts import Assembly, box, cylinder
from objectrec.model import ModelConfig, build_model, save_checkpoint
from objectrec.model.reconstructor import MonoArtReconstructor
from objectrec.proposals import (
    PROPOSALS_KEY,
    Proposal,
    ProposalConfig,
    find_proposals,
    merge_proposals,
    propose,
    sample,
)
from objectrec.protocol import CONFIDENCE_KEY, POINT_LABELS_KEY

CELL = 0.9 / 96  # the cabinets below are 0.9 m tall: one cell of the view's grid
KNOB_AT = np.array([0.2, -0.25, 0.7])  # on the front face (y = -0.25, outward -Y)


def _cabinet_meshes(knob: bool = True):
    """A 0.8 x 0.5 x 0.9 m carcass and, on its front, a procedural control knob
    (r = 3 cm) and nothing else the result will be told about."""
    carcass = box((-0.4, -0.25, 0.0), (0.4, 0.25, 0.9))
    if not knob:
        return [carcass]
    asm = Assembly()
    asm.add("body", "body", [carcass])
    control_knob(asm, "body", "knob", KNOB_AT, 0.03)
    return [carcass, *asm.parts["knob"].meshes]


@pytest.fixture(scope="module")
def knob_cabinet():
    mesh, _ = fuse(_cabinet_meshes(), resolution=96)
    return mesh


def _rigid(mesh) -> ArticulatedObject:
    """What a reconstructor that sees no part returns: the mesh as one base link."""
    return ArticulatedObject("rigid", (Link("base", mesh.copy()),), ())


def _partition(obj, mesh) -> None:
    """The result's links at rest hold the input's faces, each once."""
    placed = list(link_meshes(obj).values())
    assert sum(len(m.faces) for m in placed) == len(mesh.faces)
    area = sum(float(m.area) for m in placed)
    assert area == pytest.approx(float(mesh.area), rel=1e-9)


def test_a_knob_nobody_told_about_is_proposed_where_it_is(knob_cabinet):
    surface = sample(knob_cabinet)
    props = find_proposals(surface)
    assert [p.kind for p in props] == ["knob"]
    knob = props[0]
    assert knob.joint is JointType.CONTINUOUS
    assert abs(float(knob.axis @ [0.0, -1.0, 0.0])) > 0.99  # the face's normal
    assert np.linalg.norm(knob.pivot - KNOB_AT) < 1.5 * CELL
    assert 0.0 < knob.score <= 1.0


def test_the_knob_becomes_a_continuous_link_through_its_centre(knob_cabinet):
    obj = propose(_rigid(knob_cabinet), knob_cabinet)
    (report,) = obj.metadata[PROPOSALS_KEY]
    assert report["verdict"] == "added"
    (joint,) = obj.joints
    assert joint.type is JointType.CONTINUOUS and joint.parent == "base"
    assert joint.child == report["link"] and obj.link(joint.child).label == "knob"
    pose = forward_kinematics(obj)[joint.child]
    axis = pose[:3, :3] @ joint.axis
    assert abs(float(axis @ [0.0, -1.0, 0.0])) > 0.99
    assert np.linalg.norm(pose[:3, 3] - KNOB_AT) < 1.5 * CELL
    knob = link_meshes(obj)[joint.child]
    lo, hi = knob.bounds
    # the knob's own faces: in front of the carcass, within its radius and a cell
    assert lo[1] >= -0.25 - 0.03 - CELL and hi[1] <= -0.25 + CELL
    assert np.all(np.abs(knob.vertices[:, [0, 2]] - KNOB_AT[[0, 2]]) <= 0.03 + 2 * CELL)
    assert obj.metadata[CONFIDENCE_KEY][joint.child] == report["score"]
    _partition(obj, knob_cabinet)


def test_a_plain_box_gets_no_proposals():
    mesh, _ = fuse(_cabinet_meshes(knob=False), resolution=96)
    assert find_proposals(sample(mesh)) == []
    obj = propose(_rigid(mesh), mesh)
    assert obj.metadata[PROPOSALS_KEY] == [] and len(obj.links) == 1


def test_a_bar_handle_is_not_a_knob():
    """An elongated bump is a handle: it moves with what it is on, so no proposal."""
    bar = box((-0.1, -0.28, 0.68), (0.1, -0.25, 0.72))
    mesh, _ = fuse([*_cabinet_meshes(knob=False), bar], resolution=96)
    assert find_proposals(sample(mesh)) == []


def _stud(round_: bool):
    """A carcass with a stud 6 cm proud on its front, a separate closed piece
    (a multi-piece mesh): a 9 x 5.5 cm block or a cylinder 9 cm across; and
    the stud's proposal as a knob turning about the front's normal."""
    at = np.array([0.0, -0.25, 0.5])
    tip = at + np.array([0.0, -0.06, 0.0])
    half = np.array([0.045, 0.0, 0.0275])
    stud = cylinder(at, tip, 0.045, 32) if round_ else box(tip - half, at + half)
    mesh = trimesh.util.concatenate([box((-0.4, -0.25, 0.0), (0.4, 0.25, 0.9)), stud])
    surface = sample(mesh)
    on_stud = np.all(np.abs(surface.points - (at - [0, 0.03, 0])) <= [0.0451, 0.0301, 0.0451], 1)
    on_stud &= surface.points[:, 1] < -0.2505
    knob = Proposal("knob", 0.5, np.flatnonzero(on_stud), JointType.CONTINUOUS,
                    np.array([0.0, -1.0, 0.0]), at)  # fmt: skip
    return mesh, surface, knob


@pytest.mark.parametrize(("round_", "verdict"), [(False, "immobile"), (True, "added")])
def test_a_stud_that_cannot_turn_in_its_place_is_not_added(round_, verdict):
    """Turned about its normal, a block sweeps through the object at rest (its
    corners leave its own place): the sweep fails and no link is added; a
    round stud of the same size turns in its place and is added."""
    mesh, surface, knob = _stud(round_)
    obj = merge_proposals(_rigid(mesh), mesh, surface, [knob])
    assert [r["verdict"] for r in obj.metadata[PROPOSALS_KEY]] == [verdict]
    assert len(obj.links) == (2 if round_ else 1)
    _partition(obj, mesh)


def _two_links(mesh, in_part):
    """``mesh`` as a base and one revolute link holding the faces ``in_part`` selects."""
    centres = mesh.triangles_center
    part = in_part(centres)
    base = mesh.submesh([np.flatnonzero(~part)], append=True)
    door = mesh.submesh([np.flatnonzero(part)], append=True)
    joint = Joint("joint_1", JointType.REVOLUTE, "base", "door", axis=[0, 0, 1], limits=(0, 1.5))
    return ArticulatedObject(
        "net", (Link("base", base), Link("door", door)), (joint,),
        metadata={CONFIDENCE_KEY: {"base": 0.9, "door": 0.4}},
    )  # fmt: skip


def test_a_knob_the_result_also_sees_raises_its_confidence(knob_cabinet):
    def knob(c):  # the knob's faces, as a network that found it would give them
        return (np.linalg.norm(c - KNOB_AT, axis=1) < 0.04) & (c[:, 1] < -0.25 - CELL)

    obj = _two_links(knob_cabinet, knob)
    out = propose(obj, knob_cabinet)
    (report,) = out.metadata[PROPOSALS_KEY]
    assert report["verdict"] == "matched" and report["link"] == "door"
    assert out.metadata[CONFIDENCE_KEY]["door"] > 0.4
    assert len(out.links) == 2


def test_a_fragment_of_the_knob_the_result_found_is_the_knob(knob_cabinet):
    """A link lying inside the proposal (the network saw a piece of the knob)
    is the same part: its confidence rises and no second link is added."""

    def tip(c):  # the knob's front cap only
        radial = np.linalg.norm((c - KNOB_AT)[:, [0, 2]], axis=1)
        return (radial < 0.015) & (c[:, 1] < -0.25 - 2.5 * CELL)

    obj = _two_links(knob_cabinet, tip)
    out = propose(obj, knob_cabinet)
    (report,) = out.metadata[PROPOSALS_KEY]
    assert (report["verdict"], report["link"]) == ("matched", "door")
    assert len(out.links) == 2


def test_a_knob_on_a_movable_part_moves_with_it(knob_cabinet):
    """A knob on a door (a door's knob handle) is left on the door."""
    obj = _two_links(knob_cabinet, lambda c: c[:, 1] < -0.24)  # the whole front
    out = propose(obj, knob_cabinet)
    assert [r["verdict"] for r in out.metadata[PROPOSALS_KEY]] == ["on_part"]
    assert len(out.links) == 2 and out.metadata[CONFIDENCE_KEY]["door"] == 0.4


def test_proposals_are_a_switch_of_the_reconstructor(tmp_path, knob_cabinet):
    torch.manual_seed(0)
    tiny = ModelConfig(
        grid=16, encoder_width=8, triplane=8, triplane_width=16, d2=32, queries=6,
        decoder_layers=1, ffn=64, points=1024,
    )  # fmt: skip
    folder = save_checkpoint(tmp_path / "tiny", build_model(tiny))
    on = MonoArtReconstructor(folder, proposals=True, reobserve=0).reconstruct(knob_cabinet)
    off = MonoArtReconstructor(folder, proposals=False, reobserve=0).reconstruct(knob_cabinet)
    assert PROPOSALS_KEY not in off.metadata
    assert len(on.metadata[PROPOSALS_KEY]) == 1
    _partition(on, knob_cabinet)
    labels = on.metadata[POINT_LABELS_KEY]["labels"]
    assert labels.max() < len(on.links)


def test_every_proposal_stands_off_its_face_by_the_threshold(knob_cabinet):
    cfg = ProposalConfig(stand=3.5)  # the knob stands 2.9 cells proud of the front
    assert find_proposals(sample(knob_cabinet, cfg), cfg) == []
