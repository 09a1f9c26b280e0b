"""MonoArtReconstructor: one object's mesh in, an articulated object out.

``reconstruct(mesh)`` is its steps, each a module of this package:

- :mod:`.surface`: the mesh checked;
- :mod:`.view`: what the network looks at: the mesh cleaned and re-observed
  the way training data are, its canonical frame (centre + scale, exact
  inverse) and ``M`` surface points with normals on it;
- :mod:`.predict`: the network on those points, and on their mirror image
  in x, the two merged (the mirror ensemble);
- :mod:`.parts`: the confident queries kept in one tree, the points labelled,
  and one part per separate piece of a row of buttons;
- :mod:`.assemble`: each face labelled by its nearest point, and the links and
  joints in the input frame;
- :mod:`objectrec.proposals`: knobs and buttons the surface shows by itself,
  merged in: one the network sees raises its confidence, one it misses is
  added if it can move (``proposals``);
- :mod:`objectrec.refine`: every movable joint snapped, re-pivoted and swept
  against the geometry (``refine``).

Every face of the input goes to exactly one link; link meshes keep the
input's vertices (shifted by their link frame's origin, which forward
kinematics at rest adds back), so the object at rest is the input mesh.
Its settings are :class:`ReconstructorConfig` (:mod:`.settings`).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import torch
import trimesh

from assetio import ArticulatedObject
from objectrec.proposals import propose
from objectrec.protocol import CLEANING_KEY
from objectrec.refine import REFINE_STEPS, RefineConfig, refine, refine_steps
from objectrec.registry import UnknownOption
from objectrec.workers import blas_threads

from .assemble import assemble, label_faces
from .checkpoint import DEFAULT_CHECKPOINT, load_checkpoint
from .parts import select_parts, split_components
from .predict import MirrorConfig, Prediction, predict
from .settings import (
    RECORDED_OPTIONS,
    ReconstructorConfig,
    checkpoint_confidence,
    checkpoint_mirror,
    recorded_options,
)
from .surface import canonical_frame, check_mesh, sample_surface
from .view import network_view

__all__ = [
    "RECORDED_OPTIONS", "MirrorConfig", "MonoArtReconstructor", "Prediction",
    "ReconstructorConfig", "canonical_frame", "checkpoint_confidence", "checkpoint_mirror",
    "predict", "recorded_options", "sample_surface", "split_components",
]  # fmt: skip
# settings and steps re-exported: objectrec.train, its tests and benchmarks/ import them here

CHECKPOINT_ENV = "OBJECTREC_CHECKPOINT"
"""Environment variable naming the checkpoint folder a default-built reconstructor loads."""


class MonoArtReconstructor:
    """The trained network as an :class:`objectrec.Reconstructor`.

    Args:
        checkpoint: a checkpoint folder (``config.json`` + ``model.safetensors``);
            default: ``$OBJECTREC_CHECKPOINT`` if set (so ``objectrec eval -r
            monoart`` can score any run), else the one shipped in
            ``objectrec/weights``.
        config: inference settings; those left at None are the checkpoint's
            (:func:`recorded_options`), resolved here once.
        device: torch device the network runs on.
        **settings: :class:`ReconstructorConfig` fields that override
            ``config``'s (``objectrec eval -r monoart -O confidence=0.4``);
            any other name is an :class:`~objectrec.registry.UnknownOption`.
    """

    name = "monoart"

    def __init__(
        self,
        checkpoint: str | Path | None = None,
        config: ReconstructorConfig | None = None,
        device: str = "cpu",
        **settings,
    ) -> None:
        known = {f.name for f in dataclasses.fields(ReconstructorConfig)}
        if unknown := set(settings) - known:
            raise UnknownOption(self.name, unknown, known | {"checkpoint", "config", "device"})
        if "refine" in settings:
            refine_steps(settings["refine"])  # an unknown step is refused here, not per object
        checkpoint = checkpoint or os.environ.get(CHECKPOINT_ENV) or DEFAULT_CHECKPOINT
        config = dataclasses.replace(config or ReconstructorConfig(), **settings)
        self.config = recorded_options(checkpoint, config)
        if self.config.threads > 0:
            torch.set_num_threads(self.config.threads)
        self.model = load_checkpoint(checkpoint, device=device)

    def reconstruct(
        self, mesh: trimesh.Trimesh, *, category: str | None = None
    ) -> ArticulatedObject:
        # torch's thread count is OpenMP's, which each thread keeps for itself: a
        # thread that never set it runs part of its first forward on OpenMP's
        # default and its later ones differ in the last bits from the same call
        # made here (a kitchen's limits, built on two threads). Set here, every
        # call runs as on the thread that set the count.
        torch.set_num_threads(torch.get_num_threads())
        with blas_threads(1):  # small matrices: see objectrec.workers.blas_threads
            return self._reconstruct(mesh, category)

    def _reconstruct(self, mesh: trimesh.Trimesh, category: str | None) -> ArticulatedObject:
        check_mesh(mesh)
        cfg, net = self.config, self.model.cfg
        view, cleaning = network_view(mesh, cfg.reobserve, cfg.seed)
        frame = canonical_frame(view)
        points, normals, _ = sample_surface(
            view, cfg.points or net.points, cfg.seed, net.crease_share
        )
        canonical = frame.forward(points)
        mirror = MirrorConfig() if cfg.mirror else None
        pred = predict(self.model, canonical, normals, cfg.amp, mirror)
        parts = select_parts(pred, cfg.confidence, cfg.min_points)
        pred, (kept, parent, point_labels) = split_components(
            pred, parts, canonical, net.joint_types, cfg
        )
        face_labels = label_faces(mesh, points, point_labels)
        obj = assemble(
            mesh, frame, pred, kept, parent, face_labels, points, point_labels,
            net.part_classes, net.joint_types, category,
        )  # fmt: skip
        if cfg.proposals:
            obj = propose(obj, mesh)
        if steps := refine_steps(cfg.refine):
            obj = refine(obj, RefineConfig(**{step: step in steps for step in REFINE_STEPS}))
        return dataclasses.replace(obj, metadata={**obj.metadata, CLEANING_KEY: cleaning.as_dict()})
