"""MonoArtNet: the four components in a row, and ``build_model(cfg)``.

``forward(points, normals)`` reads like the paper's Fig. 2::

    Z = encoder(points, normals)              # voxel latent (B, d1, N_z, N_z, N_z)
    F_geo = sample_latent(Z, points)          # (B, M, d1)
    H = reasoner(points, normals, F_geo)      # (B, M, d2)
    queries = decoder(H, F_geo, points)       # Q_c, Q_p, S_p, S_o
    articulation = regressor(queries, H)      # masks, confidence, joints
    parents = tree(S_p^L, r)                  # (B, Q, Q + 1)
    local = local_motion(points, normals, masks)  # per-type motion, optional
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .config import ModelConfig
from .decoder import DualQueryMotionDecoder
from .geometry import GeometryEncoder, sample_latent
from .kinematic import ArticulationRegressor, KinematicTreePredictor, LocalMotionHead
from .reasoner import PartAwareSemanticReasoner

__all__ = ["MODULE_GROUPS", "ModelOutput", "MonoArtNet", "build_model", "load_prototypes"]

PROTOTYPES = Path(__file__).parent / "text" / "part_prototypes.npz"

MODULE_GROUPS: dict[str, tuple[str, ...]] = {
    "encoder": ("encoder",),
    "reasoner": ("reasoner",),
    "query_init": ("decoder.init",),
    "decoder": ("decoder.pos_enc", "decoder.blocks"),
    "regressor": ("regressor",),
    "tree": ("tree",),
    "local": ("local_motion",),
}
"""Parameter groups by name prefix, for the training stages' freezing schedule."""


def load_prototypes(names: tuple[str, ...]) -> torch.Tensor:
    """The fixed text prototypes (N_c, 384) of ``names``, from ``text/part_prototypes.npz``."""
    with np.load(PROTOTYPES, allow_pickle=False) as z:
        table = {str(n): e for n, e in zip(z["names"], z["embeddings"], strict=True)}
    missing = [n for n in names if n not in table]
    if missing:
        raise ValueError(f"{PROTOTYPES.name}: no prototype for part classes {missing}")
    return torch.from_numpy(np.stack([table[n] for n in names]).astype(np.float32))


@dataclass(frozen=True, eq=False)
class ModelOutput:
    """Everything the network predicts for B objects, M points, Q queries.

    Attributes:
        masks: (B, Q, M) part-mask logits.
        confidence: (B, Q) confidence logits (sigmoid: the query is a real part).
        type_logits: (B, Q, T) joint-type logits of the main head
            (``ModelConfig.joint_types``); :meth:`joint_motion` combines
            them with the local head's.
        axis: (B, Q, 3) unit joint axes.
        pivot: (B, Q, 3) points on the joint axes (Q_p + Δ_o).
        limits: (B, Q, 2) joint range as (centre, span): [centre - span, centre + span].
        part_logits: (B, Q, N_c) part-class logits S_p^L.
        aux_part_logits: S_p^l of the earlier layers, each (B, Q, N_c).
        aux_masks: with masked attention, the mask logits (B, Q, M) of the queries
            entering each refinement block; empty otherwise.
        parent_logits: (B, Q, Q + 1) parent scores; column Q is the root candidate.
        category_logits: (B, K) object-category logits S_o.
        centroids: (B, Q, 3) Q_p^L, the part centroids.
        point_features: (B, M, d2) H.
        local_type_logits: (B, Q, T) the local motion head's type logits, or
            None without one (``ModelConfig.local_motion`` = 0).
        local_axis, local_pivot, local_limits: (B, Q, T, 3), (B, Q, T, 3),
            (B, Q, T, 2) its axis, pivot and (centre, span) limits for each
            joint type, or None.
    """

    masks: torch.Tensor
    confidence: torch.Tensor
    type_logits: torch.Tensor
    axis: torch.Tensor
    pivot: torch.Tensor
    limits: torch.Tensor
    part_logits: torch.Tensor
    aux_part_logits: tuple[torch.Tensor, ...]
    parent_logits: torch.Tensor
    category_logits: torch.Tensor
    centroids: torch.Tensor
    point_features: torch.Tensor
    aux_masks: tuple[torch.Tensor, ...] = ()
    local_type_logits: torch.Tensor | None = None
    local_axis: torch.Tensor | None = None
    local_pivot: torch.Tensor | None = None
    local_limits: torch.Tensor | None = None

    def joint_motion(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Joint-type log-probabilities (B, Q, T), axes (B, Q, 3), pivots
        (B, Q, 3) and limits (B, Q, 2) of the queries.

        Without a local head, the main head's. With one, the types are the
        normalised product of both heads' distributions; a query whose most
        likely type is then not the main head's takes that type's axis, pivot
        and limits from the local head, since the main head's were made for
        the motion it believed in.
        """
        logp = self.type_logits.float().log_softmax(-1)
        axis, pivot, limits = self.axis.float(), self.pivot.float(), self.limits.float()
        if self.local_type_logits is None:
            return logp, axis, pivot, limits
        both = (logp + self.local_type_logits.float().log_softmax(-1)).log_softmax(-1)
        best = both.argmax(-1)
        switched = (best != logp.argmax(-1))[..., None]

        def of_best(x: torch.Tensor) -> torch.Tensor:  # (B, Q, T, C) -> (B, Q, C)
            index = best[..., None, None].expand(-1, -1, 1, x.shape[-1])
            return x.float().gather(2, index)[:, :, 0]

        return (
            both,
            torch.where(switched, of_best(self.local_axis), axis),
            torch.where(switched, of_best(self.local_pivot), pivot),
            torch.where(switched, of_best(self.local_limits), limits),
        )


class MonoArtNet(nn.Module):
    """points (B, M, 3), normals (B, M, 3) in the canonical frame -> :class:`ModelOutput`."""

    def __init__(
        self,
        cfg: ModelConfig,
        encoder: nn.Module,
        reasoner: PartAwareSemanticReasoner,
        decoder: DualQueryMotionDecoder,
        regressor: ArticulationRegressor,
        tree: KinematicTreePredictor,
        local_motion: LocalMotionHead | None = None,
    ) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder, self.reasoner, self.decoder = encoder, reasoner, decoder
        self.regressor, self.tree = regressor, tree
        self.local_motion = local_motion

    def features(
        self, points: torch.Tensor, normals: torch.Tensor, latent: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(F_geo (B, M, d1), H (B, M, d2)); ``latent`` (B, d1, N, N, N) replaces the encoder."""
        z = self.encoder(points, normals) if latent is None else latent
        f_geo = sample_latent(z, points, self.cfg.extent)
        return f_geo, self.reasoner(points, normals, f_geo)

    def forward(
        self,
        points: torch.Tensor,
        normals: torch.Tensor,
        latent: torch.Tensor | None = None,
        local_motion: bool = True,
    ) -> ModelOutput:
        """``local_motion=False`` leaves the local head's outputs None, for a
        caller that runs the head on the masks itself (training stage V)."""
        f_geo, h = self.features(points, normals, latent)
        q = self.decoder(h, f_geo, points, lambda qc: self.regressor.mask_logits(qc, h))
        art = self.regressor(q.content, q.position, h, points)
        parents = self.tree(q.part_logits[-1], art["representation"])
        local = {}
        if self.local_motion is not None and local_motion:
            local = self.local_motion(points, normals, art["masks"])
        return ModelOutput(
            masks=art["masks"],
            confidence=art["confidence"],
            type_logits=art["type_logits"],
            axis=art["axis"],
            pivot=art["pivot"],
            limits=art["limits"],
            part_logits=q.part_logits[-1],
            aux_part_logits=q.part_logits[:-1],
            parent_logits=parents,
            category_logits=q.category_logits,
            centroids=q.position,
            point_features=h,
            aux_masks=q.aux_masks,
            local_type_logits=local.get("type_logits"),
            local_axis=local.get("axis"),
            local_pivot=local.get("pivot"),
            local_limits=local.get("limits"),
        )

    def parameter_groups(self) -> dict[str, list[nn.Parameter]]:
        """Parameters of each of :data:`MODULE_GROUPS`."""
        out: dict[str, list[nn.Parameter]] = {name: [] for name in MODULE_GROUPS}
        for pname, p in self.named_parameters():
            for group, prefixes in MODULE_GROUPS.items():
                if any(pname == x or pname.startswith(x + ".") for x in prefixes):
                    out[group].append(p)
                    break
            else:
                raise AssertionError(f"parameter {pname} is in no group")
        return out


def build_model(cfg: ModelConfig) -> MonoArtNet:
    """The one place a :class:`ModelConfig` becomes modules."""
    return MonoArtNet(
        cfg,
        encoder=GeometryEncoder.from_config(cfg),
        reasoner=PartAwareSemanticReasoner(cfg),
        decoder=DualQueryMotionDecoder(cfg, load_prototypes(cfg.part_classes)),
        regressor=ArticulationRegressor(cfg),
        tree=KinematicTreePredictor(cfg),
        local_motion=LocalMotionHead(cfg) if cfg.local_motion else None,
    )
