"""Dual-Query Motion Decoder: content queries Q_c and position queries Q_p.

Shapes (B objects, M points, Q = N_q queries, N_c part classes, K categories):

- initialisation: pooled H (mean, max) and F_geo (mean) -> object feature g
  -> Q_c^0 (B, Q, d2), Q_p^0 (B, Q, 3) and category logits S_o (B, K);
- each of the L refinement blocks: self-attention among the queries,
  cross-attention from the queries to H (keys carry the point positions),
  feed-forward; Q_c^l = Q_c^{l-1} + Δ_c, Q_p^l = Q_p^{l-1} + Δ_p; part-class
  logits S_p^l (B, Q, N_c) are cosine similarities with the fixed text
  prototypes, whose softmax-weighted mean is fused back into Q_c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig

__all__ = ["DecoderOutput", "DualQueryMotionDecoder", "QueryInit", "RefinementBlock"]


def _mlp(cin: int, hidden: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(cin, hidden), nn.GELU(), nn.Linear(hidden, cout))


class _Attention(nn.Module):
    """Multi-head attention (B, Tq, d) x (B, Tk, d) -> (B, Tq, d)."""

    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.q, self.k, self.v = nn.Linear(dim, dim), nn.Linear(dim, dim), nn.Linear(dim, dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        B, Tq, D = q.shape
        h = self.heads

        def split(x: torch.Tensor) -> torch.Tensor:
            return x.view(B, x.shape[1], h, D // h).transpose(1, 2)

        a = F.scaled_dot_product_attention(split(self.q(q)), split(self.k(k)), split(self.v(v)))
        return self.out(a.transpose(1, 2).reshape(B, Tq, D))


class QueryInit(nn.Module):
    """(H (B, M, d2), F_geo (B, M, d1)) -> Q_c^0 (B, Q, d2), Q_p^0 (B, Q, 3), S_o (B, K)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.queries, self.d2 = cfg.queries, cfg.d2
        self.pool = _mlp(2 * cfg.d2 + cfg.d1, cfg.d2, cfg.d2)
        self.category = nn.Linear(cfg.d2, len(cfg.categories))
        self.content = nn.Linear(cfg.d2, cfg.queries * cfg.d2)
        self.position = nn.Linear(cfg.d2, cfg.queries * 3)
        nn.init.normal_(self.content.bias, std=1.0)
        nn.init.uniform_(self.position.bias, -0.4, 0.4)
        nn.init.normal_(self.position.weight, std=1e-3)

    def forward(self, h: torch.Tensor, f_geo: torch.Tensor):
        B = h.shape[0]
        g = self.pool(torch.cat([h.mean(1), h.amax(1), f_geo.mean(1)], dim=-1))
        qc = self.content(g).view(B, self.queries, self.d2)
        qp = self.position(g).view(B, self.queries, 3)
        return qc, qp, self.category(g)


class RefinementBlock(nn.Module):
    """One refinement of (Q_c, Q_p) against H; returns (Q_c, Q_p, S_p)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        d = cfg.d2
        self.norm_self, self.norm_cross, self.norm_ffn = (
            nn.LayerNorm(d),
            nn.LayerNorm(d),
            nn.LayerNorm(d),
        )
        self.self_attn = _Attention(d, cfg.heads)
        self.cross_attn = _Attention(d, cfg.heads)
        self.ffn = _mlp(d, cfg.ffn, d)
        self.delta_p = _mlp(d, d, 3)
        nn.init.zeros_(self.delta_p[-1].weight)
        nn.init.zeros_(self.delta_p[-1].bias)
        self.norm_cls = nn.LayerNorm(d)
        self.to_text = nn.Linear(d, cfg.text_dim)
        self.from_text = nn.Linear(cfg.text_dim, d)
        self.logit_scale = nn.Parameter(torch.tensor(math.log(10.0)))

    def pass_through(self) -> None:
        """Zero the last projection of every residual branch, so that the block
        returns (Q_c, Q_p) unchanged: a block inserted into a trained decoder
        starts as the identity and the network's outputs stay the same."""
        branches = (self.self_attn.out, self.cross_attn.out, self.ffn[-1], self.delta_p[-1])
        for layer in (*branches, self.from_text):
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)

    def forward(self, qc, qp, h_keys, h, pos_enc, prototypes):
        pe = pos_enc(qp)
        x = self.norm_self(qc)
        qc = qc + self.self_attn(x + pe, x + pe, x)
        qc = qc + self.cross_attn(self.norm_cross(qc) + pe, h_keys, h)
        qc = qc + self.ffn(self.norm_ffn(qc))
        qp = qp + self.delta_p(qc)
        # part-class logits against the text prototypes, and their retrieval
        z = F.normalize(self.to_text(self.norm_cls(qc)), dim=-1)
        logits = self.logit_scale.exp() * z @ prototypes.T
        qc = qc + self.from_text(logits.softmax(-1) @ prototypes)
        return qc, qp, logits


@dataclass(frozen=True, eq=False)
class DecoderOutput:
    """Refined queries and the logits the decoder predicts.

    Attributes:
        content: Q_c^L (B, Q, d2).
        position: Q_p^L (B, Q, 3), the part centroids.
        part_logits: S_p^l for every layer, each (B, Q, N_c); the last is S_p^L.
        category_logits: S_o (B, K).
    """

    content: torch.Tensor
    position: torch.Tensor
    part_logits: tuple[torch.Tensor, ...]
    category_logits: torch.Tensor


class DualQueryMotionDecoder(nn.Module):
    """(H (B, M, d2), F_geo (B, M, d1), points (B, M, 3)) -> :class:`DecoderOutput`."""

    def __init__(self, cfg: ModelConfig, prototypes: torch.Tensor) -> None:
        super().__init__()
        self.init = QueryInit(cfg)
        self.pos_enc = _mlp(3, cfg.d2, cfg.d2)
        self.blocks = nn.ModuleList(RefinementBlock(cfg) for _ in range(cfg.decoder_layers))
        self.register_buffer("prototypes", prototypes.float(), persistent=False)

    def forward(self, h: torch.Tensor, f_geo: torch.Tensor, points: torch.Tensor) -> DecoderOutput:
        qc, qp, category = self.init(h, f_geo)
        h_keys = h + self.pos_enc(points)
        logits = []
        for block in self.blocks:
            qc, qp, s = block(qc, qp, h_keys, h, self.pos_enc, self.prototypes)
            logits.append(s)
        return DecoderOutput(qc, qp, tuple(logits), category)
