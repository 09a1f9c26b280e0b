"""Dual-Query Motion Decoder: content queries Q_c and position queries Q_p.

Shapes (B objects, M points, Q = N_q queries, N_c part classes, K categories):

- initialisation: pooled H (mean, max) and F_geo (mean) -> object feature g
  -> Q_c^0 (B, Q, d2), Q_p^0 (B, Q, 3) and category logits S_o (B, K);
- each of the L refinement blocks: self-attention among the queries,
  cross-attention from the queries to H (keys carry the point positions),
  feed-forward; Q_c^l = Q_c^{l-1} + Δ_c, Q_p^l = Q_p^{l-1} + Δ_p; part-class
  logits S_p^l (B, Q, N_c) are cosine similarities with the fixed text
  prototypes, whose softmax-weighted mean is fused back into Q_c;
- with ``ModelConfig.masked_attention``, block l's cross-attention adds the
  bias g_l · log σ(m^{l-1}) (B, 1, Q, M): g_l is 10 × a learnable gate that
  starts at 0, m^{l-1} the mask logits of its input queries
  (``mask_logits(Q_c^{l-1})``, no gradient through the bias); those L masks
  are returned for deep supervision.
"""

from __future__ import annotations

import math
from collections.abc import Callable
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

    def forward(
        self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, bias: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``bias``: None, or (B, 1, Tq, Tk) added to the attention logits of every head."""
        B, Tq, D = q.shape
        h = self.heads

        def split(x: torch.Tensor) -> torch.Tensor:
            return x.view(B, x.shape[1], h, D // h).transpose(1, 2)

        a = F.scaled_dot_product_attention(
            split(self.q(q)), split(self.k(k)), split(self.v(v)), attn_mask=bias
        )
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


_LOG_FLOOR = 20.0
"""The masked-attention bias's log σ is floored at -20, so that a point no mask
covers still has a finite logit."""

_GATE_SCALE = 10.0
"""The masked-attention gate is this times its parameter: Adam moves a
parameter by about the learning rate per step, so an unscaled gate would need
10⁴ steps at 10⁻⁴ to reach 1, longer than a fine-tune."""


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
        self.mask_gate = nn.Parameter(torch.zeros(())) if cfg.masked_attention else None

    def pass_through(self) -> None:
        """Zero the last projection of every residual branch, so that the block
        returns (Q_c, Q_p) unchanged: a block inserted into a trained decoder
        starts as the identity and the network's outputs stay the same."""
        branches = (self.self_attn.out, self.cross_attn.out, self.ffn[-1], self.delta_p[-1])
        for layer in (*branches, self.from_text):
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)

    def forward(self, qc, qp, h_keys, h, pos_enc, prototypes, masks=None):
        """``masks``: None, or the mask logits (B, Q, M) of the input queries, which
        bias the cross-attention when the block has a gate (masked attention)."""
        bias = None
        if masks is not None and self.mask_gate is not None:
            log_p = F.logsigmoid(masks.detach()).clamp_min(-_LOG_FLOOR)
            bias = (_GATE_SCALE * self.mask_gate * log_p)[:, None]
        pe = pos_enc(qp)
        x = self.norm_self(qc)
        qc = qc + self.self_attn(x + pe, x + pe, x)
        qc = qc + self.cross_attn(self.norm_cross(qc) + pe, h_keys, h, bias)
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
        aux_masks: with masked attention, the mask logits (B, Q, M) of the queries
            entering each block (Q_c^0 … Q_c^{L-1}); empty otherwise.
    """

    content: torch.Tensor
    position: torch.Tensor
    part_logits: tuple[torch.Tensor, ...]
    category_logits: torch.Tensor
    aux_masks: tuple[torch.Tensor, ...] = ()


class DualQueryMotionDecoder(nn.Module):
    """(H (B, M, d2), F_geo (B, M, d1), points (B, M, 3)) -> :class:`DecoderOutput`."""

    def __init__(self, cfg: ModelConfig, prototypes: torch.Tensor) -> None:
        super().__init__()
        self.init = QueryInit(cfg)
        self.pos_enc = _mlp(3, cfg.d2, cfg.d2)
        self.blocks = nn.ModuleList(RefinementBlock(cfg) for _ in range(cfg.decoder_layers))
        self.register_buffer("prototypes", prototypes.float(), persistent=False)

    def forward(
        self,
        h: torch.Tensor,
        f_geo: torch.Tensor,
        points: torch.Tensor,
        mask_logits: Callable[[torch.Tensor], torch.Tensor] | None = None,
    ) -> DecoderOutput:
        """``mask_logits``: Q_c (B, Q, d2) -> (B, Q, M), the mask head, which
        masked attention needs (ignored without it)."""
        qc, qp, category = self.init(h, f_geo)
        h_keys = h + self.pos_enc(points)
        masked = mask_logits is not None and self.blocks[0].mask_gate is not None
        logits, masks = [], []
        for block in self.blocks:
            m = mask_logits(qc) if masked else None
            qc, qp, s = block(qc, qp, h_keys, h, self.pos_enc, self.prototypes, m)
            logits.append(s)
            if m is not None:
                masks.append(m)
        return DecoderOutput(qc, qp, tuple(logits), category, tuple(masks))
