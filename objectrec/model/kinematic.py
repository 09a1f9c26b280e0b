"""Kinematic Estimator: refined queries -> masks, confidence, joints, parent scores.

Shapes (B objects, M points, Q queries, N_c part classes, T joint types):

- masks = MLP(Q_c) · Hᵀ (B, Q, M) logits;
- per-query representation r (B, Q, d2) from Q_c, PE(Q_p), the mask-weighted
  mean of H and the mask-weighted centroid and spread of the points;
- confidence (B, Q) logit from Q_c; joint type (B, Q, T) logits; axis
  (B, Q, 3) unit; pivot = Q_p + Δ_o (B, Q, 3); limits (B, Q, 2) as
  (centre, span ≥ 0);
- parent logits (B, Q, Q + 1): entry (i, j) scores part j as the parent of
  part i, ``s_iᵀ C s_j`` with s = softmax(S_p^L) plus a bilinear term of the
  query representations; column Q is the learnable root candidate; the
  diagonal is -inf.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig

__all__ = ["ArticulationRegressor", "KinematicTreePredictor"]


def _mlp(cin: int, hidden: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(cin, hidden), nn.GELU(), nn.Linear(hidden, cout))


def _mask_moments(masks: torch.Tensor, points: torch.Tensor):
    """Mask logits (B, Q, M), points (B, M, 3) -> the normalised mask
    probabilities (B, Q, M), no gradient, and the weighted centroid and
    per-axis spread (B, Q, 3) of the points."""
    w = masks.detach().sigmoid()
    wn = w / w.sum(-1, keepdim=True).clamp_min(1e-6)
    centroid = wn @ points
    spread = (wn @ points.square() - centroid.square()).clamp_min(0).sqrt()
    return wn, centroid, spread


class ArticulationRegressor(nn.Module):
    """Masks and joint parameters of each query."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        d = cfg.d2
        self.mask_embed = _mlp(d, d, d)
        self.geom = _mlp(9, d, d)
        self.fuse = _mlp(3 * d, cfg.ffn, d)
        self.norm = nn.LayerNorm(d)
        self.confidence = _mlp(d, d, 1)
        self.joint_type = nn.Linear(d, len(cfg.joint_types))
        self.axis = nn.Linear(d, 3)
        self.offset = nn.Linear(d, 3)
        self.limits = nn.Linear(d, 2)

    def mask_logits(self, qc: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """Q_c (B, Q, d2), H (B, M, d2) -> mask logits MLP(Q_c) · Hᵀ (B, Q, M)."""
        return torch.einsum("bqd,bmd->bqm", self.mask_embed(qc), h)

    def forward(self, qc, qp, h, points):
        masks = self.mask_logits(qc, h)
        wn, centroid, spread = _mask_moments(masks, points)
        pooled = wn @ h
        geom = self.geom(torch.cat([qp, centroid, spread], dim=-1))
        r = self.norm(qc + self.fuse(torch.cat([qc, pooled, geom], dim=-1)))
        lim = self.limits(r)
        limits = torch.stack([lim[..., 0], F.softplus(lim[..., 1])], dim=-1)
        return {
            "masks": masks,
            "confidence": self.confidence(qc)[..., 0],
            "type_logits": self.joint_type(r),
            "axis": F.normalize(self.axis(r), dim=-1, eps=1e-6),
            "pivot": qp + self.offset(r),
            "limits": limits,
            "representation": r,
        }


class KinematicTreePredictor(nn.Module):
    """Parent logits (B, Q, Q + 1) from part-class logits and query representations."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        n, d = len(cfg.part_classes), cfg.d2
        self.compat = nn.Parameter(torch.zeros(n, n))
        self.root_class = nn.Parameter(torch.zeros(n))
        self.child = nn.Linear(d, d)
        self.parent = nn.Linear(d, d)
        self.root = nn.Linear(d, 1)

    def forward(self, part_logits: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
        s = part_logits.softmax(-1)
        d = r.shape[-1]
        pair = s @ self.compat @ s.transpose(1, 2)
        pair = pair + self.child(r) @ self.parent(r).transpose(1, 2) / d**0.5
        eye = torch.eye(pair.shape[1], dtype=torch.bool, device=pair.device)
        pair = pair.masked_fill(eye, float("-inf"))
        root = s @ self.root_class + self.root(r)[..., 0]
        return torch.cat([pair, root[..., None]], dim=-1)
