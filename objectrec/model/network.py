"""MonoArtNet: the four components in a row, and ``build_model(cfg)``.

``forward(points, normals)`` reads like the paper's Fig. 2::

    Z = encoder(points, normals)              # voxel latent (B, d1, N_z, N_z, N_z)
    F_geo = sample_latent(Z, points)          # (B, M, d1)
    H = reasoner(points, normals, F_geo)      # (B, M, d2)
    queries = decoder(H, F_geo, points)       # Q_c, Q_p, S_p, S_o
    articulation = regressor(queries, H)      # masks, confidence, joints
    parents = tree(S_p^L, r)                  # (B, Q, Q + 1)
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
from .kinematic import ArticulationRegressor, KinematicTreePredictor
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
        type_logits: (B, Q, T) joint-type logits (``ModelConfig.joint_types``).
        axis: (B, Q, 3) unit joint axes.
        pivot: (B, Q, 3) points on the joint axes (Q_p + Δ_o).
        limits: (B, Q, 2) joint range as (centre, span): [centre - span, centre + span].
        part_logits: (B, Q, N_c) part-class logits S_p^L.
        aux_part_logits: S_p^l of the earlier layers, each (B, Q, N_c).
        parent_logits: (B, Q, Q + 1) parent scores; column Q is the root candidate.
        category_logits: (B, K) object-category logits S_o.
        centroids: (B, Q, 3) Q_p^L, the part centroids.
        point_features: (B, M, d2) H.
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

    def joint_motion(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Joint-type log-probabilities (B, Q, T), axes (B, Q, 3), pivots
        (B, Q, 3) and limits (B, Q, 2) of the queries, in float32."""
        logp = self.type_logits.float().log_softmax(-1)
        return logp, self.axis.float(), self.pivot.float(), self.limits.float()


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
    ) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder, self.reasoner, self.decoder = encoder, reasoner, decoder
        self.regressor, self.tree = regressor, tree

    def features(
        self, points: torch.Tensor, normals: torch.Tensor, latent: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(F_geo (B, M, d1), H (B, M, d2)); ``latent`` (B, d1, N, N, N) replaces the encoder."""
        z = self.encoder(points, normals) if latent is None else latent
        f_geo = sample_latent(z, points, self.cfg.extent)
        return f_geo, self.reasoner(points, normals, f_geo)

    def forward(
        self, points: torch.Tensor, normals: torch.Tensor, latent: torch.Tensor | None = None
    ) -> ModelOutput:
        f_geo, h = self.features(points, normals, latent)
        q = self.decoder(h, f_geo, points)
        art = self.regressor(q.content, q.position, h, points)
        parents = self.tree(q.part_logits[-1], art["representation"])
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
    )
