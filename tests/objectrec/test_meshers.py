"""The robustness grid's meshers: each gives the surface it says, labelled, in the object's box."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from assetio import examples, joint_axes, link_meshes
from objectrec.data.meshers import (
    COARSE_FACES,
    MC_RESOLUTION,
    MESHERS,
    NOISE_SIGMA,
    fused,
    turn,
)
from objectrec.data.observation import ObservationConfig, transform_object
from objectrec.eval import make_sample

CONFIG = ObservationConfig(points=2000)


@pytest.fixture(scope="module")
def cabinet():
    return examples.cabinet()


@pytest.fixture(scope="module")
def observed(cabinet):
    return {name: mesher(cabinet, CONFIG, 3) for name, mesher in MESHERS.items()}


def _truth_bounds(obj, T) -> np.ndarray:
    meshes = [m.apply_transform(T) for m in link_meshes(obj).values()]
    return np.array(
        [np.min([m.bounds[0] for m in meshes], 0), np.max([m.bounds[1] for m in meshes], 0)]
    )


@pytest.mark.parametrize("name", list(MESHERS))
def test_every_point_and_face_is_labelled_and_the_box_is_the_objects(cabinet, observed, name):
    obs = observed[name]
    assert obs.points.shape == (CONFIG.points, 3) and obs.labels.shape == (CONFIG.points,)
    assert obs.face_labels.shape == (len(obs.mesh.faces),)
    for labels in (obs.labels, obs.face_labels):
        assert labels.min() >= 0 and labels.max() < len(cabinet.links)
    # the points lie on the mesh
    assert trimesh.proximity.closest_point(obs.mesh, obs.points[:200])[1].max() < 1e-4
    # the box is the truth's, mapped into the observation frame, to within a few cells
    tol = 0.02 if name != "noisy" else 0.02 + 4 * NOISE_SIGMA
    np.testing.assert_allclose(obs.mesh.bounds, _truth_bounds(cabinet, obs.transform), atol=tol)


@pytest.mark.parametrize("name", ["mc", "noisy", "coarse"])
def test_labels_agree_with_the_fused_ones_where_the_surfaces_agree(observed, name):
    """Each labelling finds the parts in the same shares as the fuser's (doors, drawers, body)."""
    share = np.bincount(observed[name].labels, minlength=5) / CONFIG.points
    reference = np.bincount(observed["fused"].labels, minlength=5) / CONFIG.points
    np.testing.assert_allclose(share, reference, atol=0.03)


def test_mc_is_a_staircase_on_the_lattice(cabinet, observed):
    """Level 0.5 of a binary grid: every vertex is the midpoint of a lattice edge, unsmoothed."""
    obs = observed["mc"]
    # the truth's longest side in the observation frame is 128 cells
    step = np.max(np.ptp(_truth_bounds(cabinet, obs.transform), axis=0)) / MC_RESOLUTION
    v = obs.mesh.vertices
    half_steps = (v - v.min(axis=0)) / (step / 2)
    np.testing.assert_allclose(half_steps, np.rint(half_steps), atol=1e-3)
    parity = np.rint(half_steps).astype(np.int64) % 2
    on_lattice = np.array([np.bincount(parity[:, a], minlength=2).argmax() for a in range(3)])
    off = (parity != on_lattice).sum(axis=1)
    assert (off == 1).all()  # two coordinates on the lattice, one half-way along an edge
    assert obs.mesh.is_watertight


def test_coarse_has_at_most_4000_faces(observed):
    assert 0.9 * COARSE_FACES <= len(observed["coarse"].mesh.faces) <= COARSE_FACES
    assert len(observed["fused"].mesh.faces) > 4 * COARSE_FACES


def test_noisy_vertices_are_off_the_fused_surface_by_about_sigma(cabinet, observed):
    obs, ref = observed["noisy"], fused(cabinet, CONFIG, 3)
    # both in the noisy observation's frame (re-normalised to its own, noisier box)
    surface = ref.mesh.copy().apply_transform(obs.transform @ np.linalg.inv(ref.transform))
    sigma = NOISE_SIGMA * np.max(surface.extents)
    dist = trimesh.proximity.closest_point(surface, obs.mesh.vertices[::20])[1]
    rms = float(np.sqrt(np.mean(dist**2)))
    # the normal component of isotropic noise has RMS sigma; the closest point can be nearer
    assert 0.6 * sigma < rms < 1.3 * sigma
    assert abs(len(obs.mesh.faces) - len(ref.mesh.faces)) <= 0.02 * len(ref.mesh.faces)


def test_turn_by_90_turns_the_axes_and_keeps_the_box_centre(cabinet):
    turned = turn(cabinet, 90.0)
    before, after = joint_axes(cabinet), joint_axes(turned)
    for name, axis in before.items():
        expected = np.array([-axis[1][1], axis[1][0], axis[1][2]])
        np.testing.assert_allclose(after[name][1], expected, atol=1e-9)
    box = _truth_bounds(cabinet, np.eye(4))
    np.testing.assert_allclose(_truth_bounds(turned, np.eye(4)).mean(0), box.mean(0), atol=1e-9)
    assert turn(cabinet, 360.0) is cabinet


@pytest.mark.parametrize("mesher", ["plain", "fused"])
def test_a_yaw_of_90_turns_truth_and_observation_together(cabinet, mesher):
    """The sample at 90° is the one at 0° turned: its truth's axes and its points alike."""
    kw = {"name": "c", "category": None, "mesher": mesher, "points": 500, "seed": 1}
    flat, turned = make_sample(cabinet, yaw=0.0, **kw), make_sample(cabinet, yaw=90.0, **kw)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    for name, axis in joint_axes(flat.gt).items():
        np.testing.assert_allclose(joint_axes(turned.gt)[name][1], R @ axis[1], atol=1e-9)
    # the observation turned the same way: the truth's surface lies on the turned points
    gt_surface = trimesh.util.concatenate(list(link_meshes(turned.gt).values()))
    assert trimesh.proximity.closest_point(gt_surface, turned.points[:200])[1].max() < 0.02
    ext_flat, ext_turned = np.ptp(flat.points, axis=0), np.ptp(turned.points, axis=0)
    np.testing.assert_allclose(ext_turned[[1, 0, 2]], ext_flat, atol=0.02)


def test_the_observation_frame_maps_the_truth(cabinet, observed):
    obs = observed["mc"]
    gt = transform_object(cabinet, obs.transform)
    assert np.ptp(_truth_bounds(gt, np.eye(4)), axis=0).max() == pytest.approx(1.0, abs=0.02)
