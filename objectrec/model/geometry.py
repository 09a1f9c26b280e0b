"""GeometryEncoder: the voxel latent Z and the point features F_geo.

The paper takes Z (N_z³ x d1) from a frozen TRELLIS generator. On a CPU we
learn it: the surface points and normals are splatted into an occupancy /
normal grid, and a small 3D CNN turns that into a d1-channel latent. Any
other source of a voxel latent over the same cube (TRELLIS's structured
latent, resampled to a dense grid) can be passed to the network instead —
see :class:`VoxelLatent` and ``MonoArtNet.forward(latent=...)``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig

__all__ = ["GeometryEncoder", "VoxelLatent", "sample_latent", "voxelize"]

_REFERENCE_POINTS = 2048
"""Occupancy is normalised to this many points, so M can change at inference."""


class VoxelLatent(torch.nn.Module):
    """What produces the voxel latent: ``(points, normals) -> Z``.

    Subclass (or duck-type) this to plug in another geometry model: ``forward``
    takes points (B, M, 3) and normals (B, M, 3) in the canonical frame and
    returns Z (B, d1, N, N, N) over the cube ``[-extent, extent]³`` (index
    order z, y, x as :func:`torch.nn.functional.grid_sample` expects).
    """

    def forward(self, points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError


def voxelize(points: torch.Tensor, normals: torch.Tensor, grid: int, extent: float) -> torch.Tensor:
    """Splat points into a (B, 4, N, N, N) grid: occupancy and mean normal.

    Each point spreads over its 8 neighbouring voxels with trilinear weights.
    Occupancy is ``1 - exp(-w * 2048 / M)`` of the accumulated weight w, so it
    does not depend on M much; the normal channels are the weighted mean
    normal. Index order is (z, y, x).
    """
    B, M, _ = points.shape
    u = ((points / extent).clamp(-1, 1) + 1) * 0.5 * (grid - 1)
    base = u.floor().clamp(0, grid - 2)
    frac = u - base
    base = base.long()
    weight_sum = points.new_zeros(B, grid**3)
    normal_sum = points.new_zeros(B, 3, grid**3)
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (
                    (frac[..., 0] if dx else 1 - frac[..., 0])
                    * (frac[..., 1] if dy else 1 - frac[..., 1])
                    * (frac[..., 2] if dz else 1 - frac[..., 2])
                )
                idx = ((base[..., 2] + dz) * grid + (base[..., 1] + dy)) * grid + base[..., 0] + dx
                weight_sum.scatter_add_(1, idx, w)
                normal_sum.scatter_add_(
                    2, idx[:, None].expand(-1, 3, -1), normals.transpose(1, 2) * w[:, None]
                )
    occupancy = 1 - torch.exp(-weight_sum * (_REFERENCE_POINTS / M))
    normal = normal_sum / weight_sum.clamp_min(1e-6)[:, None]
    out = torch.cat([occupancy[:, None], normal * occupancy[:, None]], dim=1)
    return out.view(B, 4, grid, grid, grid)


def sample_latent(latent: torch.Tensor, points: torch.Tensor, extent: float) -> torch.Tensor:
    """Trilinear interpolation of Z (B, C, N, N, N) at points (B, M, 3) -> (B, M, C)."""
    g = (points / extent).clamp(-1, 1)[:, :, None, None, :]
    f = F.grid_sample(latent, g, mode="bilinear", padding_mode="border", align_corners=True)
    return f[:, :, :, 0, 0].transpose(1, 2)


def _block(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    groups = 4 if cout % 4 == 0 else 1
    return nn.Sequential(
        nn.Conv3d(cin, cout, 3, stride=stride, padding=1, bias=False),
        nn.GroupNorm(groups, cout),
        nn.SiLU(),
    )


class GeometryEncoder(VoxelLatent):
    """A small 3D CNN: occupancy/normal grid (4 ch, N_z³) -> Z (d1 ch, (N_z/2)³).

    The first convolution has stride 2, so the work happens at half
    resolution (3D convolutions dominate a CPU training step otherwise); Z is
    sampled trilinearly, so its resolution is free to differ from the
    occupancy grid's. Shapes: points, normals (B, M, 3) -> Z (B, d1, N_z/2,
    N_z/2, N_z/2).
    """

    def __init__(self, grid: int, extent: float, width: int, d1: int) -> None:
        super().__init__()
        self.grid, self.extent = grid, extent
        self.stem = _block(4, width, stride=2)
        self.body = nn.Sequential(_block(width, 2 * width), _block(2 * width, 2 * width))
        self.head = nn.Conv3d(2 * width + width, d1, 1)

    @classmethod
    def from_config(cls, cfg: ModelConfig) -> GeometryEncoder:
        return cls(cfg.grid, cfg.extent, cfg.encoder_width, cfg.d1)

    def forward(self, points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            x = voxelize(points, normals, self.grid, self.extent)
        a = self.stem(x)
        return self.head(torch.cat([a, self.body(a)], dim=1))
