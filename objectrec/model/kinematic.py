"""Kinematic Estimator: refined queries -> masks, confidence, joints, parent scores.

Shapes (B objects, M points, Q queries, N_c part classes, T joint types):

- masks = MLP(Q_c) · Hᵀ (B, Q, M) logits;
- per-query representation r (B, Q, d2) from Q_c, PE(Q_p), the mask-weighted
  mean of H and the mask-weighted centroid and spread of the points;
- confidence (B, Q) logit from Q_c; joint type (B, Q, T) logits; axis
  (B, Q, 3) unit; pivot = Q_p + Δ_o (B, Q, 3); limits (B, Q, 2) as
  (centre, span ≥ 0);
- with ``ModelConfig.local_motion`` = K > 0, joint-type logits (B, Q, T) and
  per-type axes, pivots and limits (B, Q, T, ·) from K points of each query's
  neighbourhood alone (:class:`LocalMotionHead`);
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

__all__ = ["ArticulationRegressor", "KinematicTreePredictor", "LocalMotionHead"]


def _mlp(cin: int, hidden: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(cin, hidden), nn.GELU(), nn.Linear(hidden, cout))


def _mask_moments(masks: torch.Tensor, points: torch.Tensor):
    """Mask logits (B, Q, M), points (B, M, 3) -> the mask probabilities w and
    their normalised weights (B, Q, M), no gradient, and the weighted centroid
    and per-axis spread (B, Q, 3) of the points."""
    w = masks.detach().sigmoid()
    wn = w / w.sum(-1, keepdim=True).clamp_min(1e-6)
    centroid = wn @ points
    spread = (wn @ points.square() - centroid.square()).clamp_min(0).sqrt()
    return w, wn, centroid, spread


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
        _, wn, centroid, spread = _mask_moments(masks, points)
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


class LocalMotionHead(nn.Module):
    """A second motion head that reads only each query's part and its surroundings.

    Each query's part is its mask, σ(logit) > 0.5, with mask-weighted centre c
    and half-extent e = √3 × the weighted spread per axis (a box's). K/2 points
    are drawn from the part and K/2 from the points around it that are not in
    it (|x - c| ≤ 1.5 e + 0.06 per axis), with replacement. Each point enters
    as (x - c) / s, its normal, its mask probability and log s, with
    s = 1.5 max(e) + 0.03; a PointNet (shared MLP, max and mean pool) maps them
    to joint-type logits (B, Q, T) and, for every type, an axis (B, Q, T, 3), a
    pivot c + s Δ (B, Q, T, 3) and limits (centre, span ≥ 0) (B, Q, T, 2).
    Nothing global enters: not the point features H, not c, so that a part the
    training data only showed in other objects is read by its own shape and the
    body around its joint. No gradient reaches the masks.

    The draw is random in training and seeded (0) in eval mode, so that
    inference is deterministic.
    """

    _FEATURES = 8

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.points = cfg.local_motion
        self.types = len(cfg.joint_types)
        self.point = nn.Sequential(
            nn.Linear(self._FEATURES, 64), nn.GELU(), nn.Linear(64, 128), nn.GELU(),
            nn.Linear(128, 256),
        )  # fmt: skip
        self.type_head = _mlp(512, 128, self.types)
        self.motion_head = _mlp(512, 256, self.types * 8)

    def neighbourhood(
        self, points: torch.Tensor, normals: torch.Tensor, masks: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(B, M, 3), (B, M, 3), mask logits (B, Q, M) -> (features (B, Q, K, 8),
        centres c (B, Q, 3), scales s (B, Q, 1))."""
        B, Q, M = masks.shape
        points, normals = points.float(), normals.float()
        w, _, centre, spread = _mask_moments(masks.float(), points)
        half = (3**0.5 * spread).clamp_min(0.01)
        scale = 1.5 * half.amax(-1, keepdim=True) + 0.03
        rel = points[:, None] - centre[:, :, None]
        inside = w > 0.5
        near = (rel.abs() <= (1.5 * half + 0.06)[:, :, None]).all(-1) & ~inside
        # every row positive: a part of no point falls back to its mask
        # probabilities (to every point where those underflow to 0), a part
        # with nothing around it to its own points
        p_in = inside.float() + 1e-6 * w + 1e-30
        p_out = near.float() + 1e-6 * inside.float() + 1e-12
        generator = None
        if not self.training:
            generator = torch.Generator(device=points.device).manual_seed(0)
        k = self.points // 2
        idx = torch.cat(
            [
                torch.multinomial(p.view(B * Q, M), k, replacement=True, generator=generator)
                for p in (p_in, p_out)
            ],
            dim=-1,
        ).view(B, Q, 2 * k)

        def take(x: torch.Tensor) -> torch.Tensor:  # (B, Q, M, C) -> (B, Q, K, C)
            return x.gather(2, idx[..., None].expand(-1, -1, -1, x.shape[-1]))

        features = torch.cat(
            [
                take(rel) / scale[:, :, None],
                take(normals[:, None].expand(B, Q, M, 3)),
                take(w[..., None]),
                scale.log()[:, :, None].expand(B, Q, 2 * k, 1),
            ],
            dim=-1,
        )
        return features, centre, scale

    def forward(
        self, points: torch.Tensor, normals: torch.Tensor, masks: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        features, centre, scale = self.neighbourhood(points, normals, masks)
        h = self.point(features)
        z = torch.cat([h.amax(2), h.mean(2)], dim=-1)
        B, Q, _ = z.shape
        m = self.motion_head(z).view(B, Q, self.types, 8)
        return {
            "type_logits": self.type_head(z),
            "axis": F.normalize(m[..., :3], dim=-1, eps=1e-6),
            "pivot": centre[:, :, None] + scale[:, :, None] * m[..., 3:6],
            "limits": torch.stack([m[..., 6], F.softplus(m[..., 7])], dim=-1),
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
