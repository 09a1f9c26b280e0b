"""Hungarian matching of predicted queries to true parts (paper A.1).

The cost of giving query q the true part p is a weighted sum of the binary
cross-entropy and the Dice loss between q's mask logits and p's mask, and
``scipy.optimize.linear_sum_assignment`` picks, per object, the one-to-one
assignment of least total cost. Unmatched queries are null predictions.

Optionally (``score > 0``) the cost also rewards q's confidence, ``- score *
σ(c_q)``, as Mask2Former's class cost does: among queries with near-equal
masks the one already confident is matched, so duplicates stop sharing the
confidence target. The paper's cost is masks alone (``score = 0``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from scipy.optimize import linear_sum_assignment

__all__ = ["HungarianMatcher", "mask_cost"]


def mask_cost(
    logits: torch.Tensor, masks: torch.Tensor, bce: float = 1.0, dice: float = 1.0
) -> torch.Tensor:
    """Pairwise cost (Q, P) between mask logits (Q, M) and true masks (P, M).

    ``bce`` weights the mean binary cross-entropy over the points, ``dice``
    the Dice loss ``1 - (2 |σ(x)·y| + 1) / (|σ(x)| + |y| + 1)``.
    """
    x = logits.float()
    y = masks.float()
    M = x.shape[1]
    cost_bce = (F.softplus(x).sum(1, keepdim=True) - x @ y.T) / M
    p = x.sigmoid()
    cost_dice = 1 - (2 * p @ y.T + 1) / (p.sum(1, keepdim=True) + y.sum(1)[None, :] + 1)
    return bce * cost_bce + dice * cost_dice


class HungarianMatcher:
    """``matcher(logits (B, Q, M), masks [(P_b, M)], confidence (B, Q))``.

    Returns one ``(query_idx, part_idx)`` pair of index tensors per object.

    Each pair has length min(Q, P_b), sorted by query.
    ``confidence`` (logits) is used only when ``score > 0``.
    """

    def __init__(self, bce: float = 1.0, dice: float = 1.0, score: float = 0.0) -> None:
        self.bce, self.dice, self.score = bce, dice, score

    @torch.no_grad()
    def __call__(
        self,
        logits: torch.Tensor,
        masks: Sequence[torch.Tensor],
        confidence: torch.Tensor | None = None,
    ) -> list[tuple[torch.Tensor, torch.Tensor]]:
        out = []
        for b, (x, y) in enumerate(zip(logits, masks, strict=True)):
            if len(y) == 0:
                empty = torch.zeros(0, dtype=torch.int64)
                out.append((empty, empty))
                continue
            cost = mask_cost(x, y, self.bce, self.dice)
            if self.score > 0 and confidence is not None:
                cost = cost - self.score * confidence[b].float().sigmoid()[:, None]
            cost = cost.cpu().numpy()
            q, p = linear_sum_assignment(np.nan_to_num(cost, nan=1e6, posinf=1e6))
            out.append(
                (torch.as_tensor(q, dtype=torch.int64), torch.as_tensor(p, dtype=torch.int64))
            )
        return out
