"""Part-Aware Semantic Reasoner: F_geo -> tri-planes -> Part Contrast Transformer -> H.

Shapes (B objects, M points, N_t tri-plane resolution):

- ``project``: points (B, M, 3), F_geo (B, M, d1) -> F_tri (B, 3, d1 + 1, N_t, N_t)
  (per-plane weighted mean of the features splatted bilinearly, plus the
  point density); planes in XY, YZ, ZX order.
- Part Contrast Transformer: the 3 N_t² cells as tokens, self-attention
  across all three planes -> F'_tri (B, 3, w, N_t, N_t).
- ``TriQuery``: bilinear samples of the three refined planes at each point,
  concatenated -> (B, M, 3 w); an MLP lifts them (with F_geo, a skip the
  paper does not have, so detail finer than a tri-plane cell survives) to
  H (B, M, d2).
- ``LocalGeometry`` (``local_k > 0``, not in the paper): EdgeConv over each
  point's k nearest surface points (offsets and normals), max- and
  mean-pooled -> (B, M, w_l), projected and added to H; the projection starts
  at zero, so a checkpoint without the branch warm-starts one with it.
- ``fourier_features`` (``position_bands > 0``, not in the paper): sin and
  cos of 2^k π x of each coordinate (B, M, 6 · bands), projected to d2
  (zero-initialised, like the local branch) and added to H.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig

__all__ = [
    "LocalGeometry", "PartAwareSemanticReasoner", "fourier_features", "project_triplanes",
    "triquery",
]  # fmt: skip

_PLANES = ((0, 1), (1, 2), (2, 0))
"""Coordinate pairs (u, v) of the XY, YZ and ZX planes."""


def project_triplanes(
    points: torch.Tensor, feats: torch.Tensor, res: int, extent: float
) -> torch.Tensor:
    """Splat point features onto the three planes: (B, 3, C + 1, res, res).

    Channel C (the last) is ``log1p`` of the accumulated bilinear weight
    (point density); the others are the weighted mean feature.
    """
    B, M, C = feats.shape
    planes = []
    for a, b in _PLANES:
        uv = ((points[..., (a, b)] / extent).clamp(-1, 1) + 1) * 0.5 * (res - 1)
        base = uv.floor().clamp(0, res - 2)
        frac = uv - base
        base = base.long()
        acc = feats.new_zeros(B, C, res * res)
        wsum = feats.new_zeros(B, res * res)
        for du in (0, 1):
            for dv in (0, 1):
                w = (frac[..., 0] if du else 1 - frac[..., 0]) * (
                    frac[..., 1] if dv else 1 - frac[..., 1]
                )
                # row = v, column = u (grid_sample's x is the last axis)
                idx = (base[..., 1] + dv) * res + base[..., 0] + du
                acc = acc.scatter_add(
                    2, idx[:, None].expand(-1, C, -1), (feats * w[..., None]).transpose(1, 2)
                )
                wsum = wsum.scatter_add(1, idx, w)
        mean = acc / wsum.clamp_min(1e-6)[:, None]
        density = torch.log1p(wsum * (2048 / M))[:, None]
        planes.append(torch.cat([mean, density], dim=1).view(B, C + 1, res, res))
    return torch.stack(planes, dim=1)


def fourier_features(points: torch.Tensor, bands: int) -> torch.Tensor:
    """sin and cos of 2^k π x, k < bands, of points (B, M, 3) -> (B, M, 6 bands)."""
    freqs = math.pi * 2.0 ** torch.arange(bands, device=points.device, dtype=points.dtype)
    x = (points[..., None] * freqs).flatten(-2)
    return torch.cat([x.sin(), x.cos()], dim=-1)


def triquery(planes: torch.Tensor, points: torch.Tensor, extent: float) -> torch.Tensor:
    """Bilinear samples of planes (B, 3, C, R, R) at points (B, M, 3) -> (B, M, 3 C)."""
    out = []
    for k, (a, b) in enumerate(_PLANES):
        g = (points[..., (a, b)] / extent).clamp(-1, 1)[:, :, None, :]
        f = F.grid_sample(
            planes[:, k], g, mode="bilinear", padding_mode="border", align_corners=True
        )
        out.append(f[..., 0].transpose(1, 2))
    return torch.cat(out, dim=-1)


class _TransformerLayer(nn.Module):
    """Pre-norm self-attention + feed-forward over tokens (B, T, w)."""

    def __init__(self, width: int, heads: int, ffn: int) -> None:
        super().__init__()
        self.heads = heads
        self.norm1 = nn.LayerNorm(width)
        self.qkv = nn.Linear(width, 3 * width)
        self.proj = nn.Linear(width, width)
        self.norm2 = nn.LayerNorm(width)
        self.ffn = nn.Sequential(nn.Linear(width, ffn), nn.GELU(), nn.Linear(ffn, width))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, T, W = x.shape
        q, k, v = self.qkv(self.norm1(x)).view(B, T, 3, self.heads, W // self.heads).unbind(2)
        a = F.scaled_dot_product_attention(q.transpose(1, 2), k.transpose(1, 2), v.transpose(1, 2))
        x = x + self.proj(a.transpose(1, 2).reshape(B, T, W))
        return x + self.ffn(self.norm2(x))


class LocalGeometry(nn.Module):
    """points, normals (B, M, 3) -> (B, M, d2): EdgeConv over k nearest neighbours.

    Edge features of point i and neighbour j are ``((p_j - p_i) / scale, n_j,
    n_i)``; a shared MLP maps each edge to ``width`` channels, max and mean
    over the k edges are concatenated and projected to d2. ``scale`` (0.05,
    a few point spacings) keeps the offsets near unit size.
    """

    scale = 0.05

    def __init__(self, k: int, width: int, d2: int) -> None:
        super().__init__()
        self.k = k
        self.edge = nn.Sequential(
            nn.Linear(9, width), nn.GELU(), nn.Linear(width, width), nn.GELU()
        )
        self.out = nn.Linear(2 * width, d2)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    @staticmethod
    def neighbours(points: torch.Tensor, k: int, chunk: int = 2048) -> torch.Tensor:
        """Indices (B, M, k) of each point's k nearest other points.

        Distances are taken ``chunk`` query points at a time, so memory grows
        as chunk × M, not M² (16k points: 1 GB at once, 128 MB in chunks).
        On the CPU a k-d tree finds them (exact distances; 17x faster at 2 x
        8192 points, the same neighbours for 99.9 % of the points).
        """
        if points.device.type == "cpu":
            from scipy.spatial import cKDTree

            x = points.detach().double().numpy()
            k = min(k, x.shape[1] - 1)
            workers = torch.get_num_threads()  # the same neighbours for any count
            idx = [cKDTree(b).query(b, k + 1, workers=workers)[1][:, 1:] for b in x]
            return torch.from_numpy(np.stack(idx)).long()
        with torch.no_grad():
            p = points.float()
            k = min(k, points.shape[1] - 1)
            parts = [
                torch.cdist(p[:, i : i + chunk], p).topk(k + 1, dim=-1, largest=False).indices
                for i in range(0, p.shape[1], chunk)
            ]
            return torch.cat(parts, dim=1)[..., 1:]

    def forward(self, points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
        B, M, _ = points.shape
        idx = self.neighbours(points, self.k)  # (B, M, k)
        flat = idx.reshape(B, -1, 1).expand(-1, -1, 3)
        p_j = points.gather(1, flat).view(B, M, -1, 3)
        n_j = normals.gather(1, flat).view(B, M, -1, 3)
        n_i = normals[:, :, None].expand_as(n_j)
        edges = torch.cat([(p_j - points[:, :, None]) / self.scale, n_j, n_i], dim=-1)
        e = self.edge(edges)
        return self.out(torch.cat([e.amax(2), e.mean(2)], dim=-1))


class PartAwareSemanticReasoner(nn.Module):
    """points, normals (B, M, 3), F_geo (B, M, d1) -> H (B, M, d2)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.res, self.extent = cfg.triplane, cfg.extent
        w = cfg.triplane_width
        self.lift = nn.Linear(cfg.d1 + 1, w)
        self.position = nn.Parameter(torch.randn(3 * cfg.triplane**2, w) * 0.02)
        self.layers = nn.ModuleList(
            _TransformerLayer(w, cfg.contrast_heads, 2 * w) for _ in range(cfg.contrast_layers)
        )
        self.norm = nn.LayerNorm(w)
        self.log_temperature = nn.Parameter(torch.tensor(math.log(0.1)))
        """log τ of the triplet loss's similarity exp(cos / τ) (learnable, paper A.1)."""
        self.mlp = nn.Sequential(
            nn.Linear(3 * w + cfg.d1 + 3, cfg.d2), nn.GELU(), nn.Linear(cfg.d2, cfg.d2)
        )
        self.local = (
            LocalGeometry(cfg.local_k, cfg.local_width, cfg.d2) if cfg.local_k > 0 else None
        )
        self.bands = cfg.position_bands
        self.fourier = nn.Linear(6 * self.bands, cfg.d2) if self.bands > 0 else None
        if self.fourier is not None:
            nn.init.zeros_(self.fourier.weight)
            nn.init.zeros_(self.fourier.bias)

    def forward(
        self, points: torch.Tensor, normals: torch.Tensor, f_geo: torch.Tensor
    ) -> torch.Tensor:
        B = points.shape[0]
        R = self.res
        tri = project_triplanes(points, f_geo, R, self.extent)  # (B, 3, d1+1, R, R)
        tokens = tri.permute(0, 1, 3, 4, 2).reshape(B, 3 * R * R, -1)
        x = self.lift(tokens) + self.position
        for layer in self.layers:
            x = layer(x)
        x = self.norm(x)
        refined = x.view(B, 3, R, R, -1).permute(0, 1, 4, 2, 3)  # (B, 3, w, R, R)
        feats = [triquery(refined, points, self.extent), f_geo, normals]
        h = self.mlp(torch.cat(feats, dim=-1))
        if self.local is not None:
            h = h + self.local(points, normals)
        if self.fourier is not None:
            h = h + self.fourier(fourier_features(points, self.bands))
        return h
