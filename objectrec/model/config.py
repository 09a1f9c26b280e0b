"""The network's configuration: one frozen dataclass, one docstring per field."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from ..data.targets import JOINT_TYPES
from .vocab import CATEGORIES, PART_CLASSES

__all__ = ["ModelConfig"]


SIZE_LIMITS: dict[str, int] = {
    "grid": 96, "d1": 32, "encoder_width": 64, "triplane": 96, "triplane_width": 128,
    "local_k": 64, "local_width": 128, "position_bands": 16, "contrast_layers": 8,
    "contrast_heads": 16, "heads": 16, "d2": 512, "queries": 128, "decoder_layers": 12,
    "ffn": 2048, "text_dim": 1024, "points": 65536,
}  # fmt: skip
"""Upper bounds on the sizes a ``config.json`` may ask for, checked before any
allocation: each 3-8 times the shipped value, so a crafted file cannot ask
for tens of GiB (a network at every bound holds about 110 M parameters)."""


@dataclass(frozen=True)
class ModelConfig:
    """Sizes of the CPU MonoArt network (paper values in brackets).

    The defaults are the shipped network's (``objectrec/weights/config.json``,
    ``objectrec/configs/monoart.json``). Points live in the canonical frame
    (bounding-box centre at the origin, longest side 1), so every coordinate is
    within about ±0.5.
    """

    grid: int = 32
    """N_z, resolution of the occupancy/normal grid; the learned latent Z is
    (N_z / 2)³ [TRELLIS: 64³]."""
    extent: float = 0.55
    """Half side of the cube the voxel grid and the tri-planes cover."""
    d1: int = 8
    """Channels of the voxel latent Z and of F_geo [8]."""
    encoder_width: int = 16
    """Channels of the GeometryEncoder's 3D CNN."""
    triplane: int = 24
    """N_t, tri-plane resolution [128]."""
    triplane_width: int = 32
    """Token width inside the Part Contrast Transformer (tokens are lifted
    from d1 + 1 channels: the projected features and the point density)."""
    local_k: int = 16
    """k nearest neighbours of the local point branch (EdgeConv over the
    surface points, added to H) that sees detail finer than a tri-plane cell
    or a latent voxel: knobs, buttons, the gaps between drawer fronts. 0: off
    (the paper has no such branch)."""
    local_width: int = 32
    """Channels of the local point branch."""
    position_bands: int = 8
    """Octaves of the Fourier encoding of each point's position added to H
    (sin and cos of 2^k π x, k < position_bands, per coordinate; projected,
    zero-initialised): sharp positional detail, so that a mask can end at a
    seam or separate two neighbouring buttons that share a tri-plane cell.
    0: off (the paper has no such term)."""
    contrast_layers: int = 2
    """Self-attention layers of the Part Contrast Transformer."""
    contrast_heads: int = 2
    """Attention heads of the Part Contrast Transformer (3 N_t² tokens: the
    attention's cost grows with the number of heads)."""
    heads: int = 4
    """Attention heads of the decoder."""
    d2: int = 128
    """Width of the point embeddings H and of the content queries [448]."""
    queries: int = 24
    """N_q, dual queries: the most parts an object can have [100]."""
    decoder_layers: int = 6
    """L, refinement blocks of the Dual-Query Motion Decoder [6]."""
    ffn: int = 256
    """Hidden width of the feed-forward layers."""
    text_dim: int = 384
    """Dimension of the fixed text prototypes (all-MiniLM-L6-v2)."""
    part_classes: tuple[str, ...] = PART_CLASSES
    """N_c semantic part classes of the part-class head."""
    categories: tuple[str, ...] = CATEGORIES
    """Object categories of the auxiliary category head."""
    joint_types: tuple[str, ...] = JOINT_TYPES
    """Joint types of the type head: :data:`objectrec.data.targets.JOINT_TYPES`
    (``assetio.JointType`` order). Recorded in a checkpoint's ``config.json``
    and checked against that order when it is read."""
    points: int = 8192
    """M, surface points the reconstructor samples per object [100k]."""
    crease_share: float = 0.5
    """Share of the M points the reconstructor draws at creases rather than by
    area (:func:`objectrec.sampling.sample_surface`): the share the training
    data were sampled with (their ``ObservationConfig.crease_share``), which
    ``objectrec train`` copies here. 0: by area alone (the paper's sampling)."""

    def __post_init__(self) -> None:
        if tuple(self.joint_types) != JOINT_TYPES:
            raise ValueError(
                f"ModelConfig.joint_types: must be {list(JOINT_TYPES)} (assetio.JointType "
                f"order, which the type head indexes), got {list(self.joint_types)}"
            )
        if self.local_k < 0 or self.local_width <= 0:
            raise ValueError("ModelConfig: local_k must be >= 0 and local_width > 0")
        if self.position_bands < 0:
            raise ValueError(f"ModelConfig.position_bands: must be >= 0, got {self.position_bands}")
        if not 0.0 <= self.crease_share < 1.0:
            raise ValueError(
                f"ModelConfig.crease_share: must be in [0, 1), got {self.crease_share}"
            )
        for name in ("grid", "d1", "triplane", "triplane_width", "d2", "queries", "heads"):
            if getattr(self, name) <= 0:
                raise ValueError(f"ModelConfig.{name}: must be > 0, got {getattr(self, name)}")
        for name, most in SIZE_LIMITS.items():  # before anything is allocated from them
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value > most:
                raise ValueError(f"ModelConfig.{name}: must be an integer <= {most}, got {value!r}")
        if self.d2 % self.heads or self.triplane_width % self.contrast_heads:
            raise ValueError(
                "ModelConfig: d2 (triplane_width) must be a multiple of heads (contrast_heads)"
            )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"ModelConfig: unknown fields {unknown}")
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**values)
