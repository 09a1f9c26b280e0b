"""The paper's losses (App. A.1) as named terms; weights applied in one place.

``SetCriterion(cfg)(output, batch, terms)`` matches queries to parts, then
computes every requested term by name (``loss_<group>`` methods, selected by
:data:`_GROUPS`), and returns the weighted total and the unweighted terms:

- ``triplet``: ℓ_triplet over point embeddings H, learnable temperature τ;
- ``mask_focal``, ``mask_dice``: ℓ_mask on matched queries (focal γ, Dice);
- ``score``: quality focal loss of the confidence against the matched mask
  IoU (0 for unmatched queries);
- ``category``: CE of the object category;
- ``part_class``: CE of the part class S_p^l of matched queries, every layer;
- ``type``, ``axis`` (1 - |cos|), ``origin`` (L1, angular joints), ``limits``
  (L1 of centre and span, limited joints; the true limits are read along the
  predicted axis's sign, since the axis term is unsigned): ℓ_motion on
  matched queries;
- ``structure``: CE of the parent of each matched query over the queries and
  the root candidate.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
import torch.nn.functional as F

from objectrec.model.network import ModelOutput

from .config import MOTION_TERMS, TrainConfig
from .matcher import HungarianMatcher
from .targets import Batch

__all__ = ["SetCriterion"]

_GROUPS: dict[str, tuple[str, ...]] = {
    "triplet": ("triplet",),
    "masks": ("mask_focal", "mask_dice", "score"),
    "category": ("category",),
    "part_class": ("part_class",),
    "motion": MOTION_TERMS,
    "structure": ("structure",),
}


class SetCriterion:
    """Matching + named loss terms, weighted by ``TrainConfig.weights``."""

    def __init__(self, cfg: TrainConfig, log_temperature: torch.Tensor) -> None:
        self.cfg = cfg
        self.weights = dict(cfg.weights)
        self.matcher = HungarianMatcher(cfg.match_bce, cfg.match_dice, cfg.match_score)
        self.log_temperature = log_temperature
        self.generator = torch.Generator().manual_seed(cfg.seed)

    def __call__(
        self,
        out: ModelOutput,
        batch: Batch,
        terms: Iterable[str],
        motion_scale: float = 1.0,
        matches=None,
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The weighted sum of ``terms`` and each term. ``matches``, from
        :meth:`match` on outputs with the same masks, is used instead of
        matching again."""
        terms = tuple(terms)
        if matches is None and any(t != "triplet" and t != "category" for t in terms):
            matches = self.match(out, batch)
        values: dict[str, torch.Tensor] = {}
        for group, names in _GROUPS.items():
            if any(t in names for t in terms):
                values.update(getattr(self, f"loss_{group}")(out, batch, matches))
        total = out.point_features.new_zeros((), dtype=torch.float32)
        for name in terms:
            scale = motion_scale if name in MOTION_TERMS else 1.0
            total = total + self.weights[name] * scale * values[name]
        return total, {name: values[name] for name in terms}

    def match(self, out: ModelOutput, batch: Batch):
        """Per object, (query ids, part ids) of the Hungarian matching."""
        return self.matcher(out.masks, [p.masks for p in batch.parts], out.confidence)

    # --- terms ----------------------------------------------------------------

    def loss_triplet(self, out: ModelOutput, batch: Batch, matches) -> dict[str, torch.Tensor]:
        """ℓ_triplet = -½ [log s_ab / (s_ab + s_ac) + log s_ab / (s_ab + s_bc)]."""
        h = F.normalize(out.point_features.float(), dim=-1)
        tau = self.log_temperature.exp()
        losses = []
        n = self.cfg.triplets
        for b in range(h.shape[0]):
            labels = batch.labels[b]
            M = len(labels)
            if labels.unique().numel() < 2:
                continue
            g = self.generator
            a = torch.randint(M, (n,), generator=g).to(labels.device)
            # positives: a random point of the anchor's part; negatives: of another part
            same = labels[None, :] == labels[a][:, None]
            noise = torch.rand(n, M, generator=g).to(h.device)
            pos = torch.where(same, noise, -1.0).argmax(1)
            neg = torch.where(~same, noise, -1.0).argmax(1)
            valid = (~same).any(1)
            a, pos, neg = a[valid], pos[valid], neg[valid]
            ha, hb, hc = h[b, a], h[b, pos], h[b, neg]
            s_ab = (ha * hb).sum(-1) / tau
            s_ac = (ha * hc).sum(-1) / tau
            s_bc = (hb * hc).sum(-1) / tau
            l1 = -(s_ab - torch.logaddexp(s_ab, s_ac))
            l2 = -(s_ab - torch.logaddexp(s_ab, s_bc))
            losses.append(0.5 * (l1 + l2).mean())
        if not losses:
            return {"triplet": h.sum() * 0}
        return {"triplet": torch.stack(losses).mean()}

    def loss_masks(self, out: ModelOutput, batch: Batch, matches) -> dict[str, torch.Tensor]:
        """Focal + Dice on matched masks; quality focal loss on every confidence."""
        gamma, beta = self.cfg.focal_gamma, self.cfg.score_beta
        focal, dice, score = [], [], []
        for b, (q, p) in enumerate(matches):
            y = batch.parts[b].masks[p].float()
            x = out.masks[b, q].float()
            prob = x.sigmoid()
            ce = F.binary_cross_entropy_with_logits(x, y, reduction="none")
            pt = prob * y + (1 - prob) * (1 - y)
            focal.append((ce * (1 - pt) ** gamma).mean(1))
            dice.append(1 - (2 * (prob * y).sum(1) + 1) / (prob.sum(1) + y.sum(1) + 1))
            with torch.no_grad():
                hard = x > 0
                inter = (hard & (y > 0.5)).sum(1).float()
                union = (hard | (y > 0.5)).sum(1).float()
                target = torch.zeros_like(out.confidence[b], dtype=torch.float32)
                target[q] = inter / union.clamp_min(1)
            c = out.confidence[b].float()
            qfl = (c.sigmoid() - target).abs() ** beta * F.binary_cross_entropy_with_logits(
                c, target, reduction="none"
            )
            score.append(qfl.sum() / max(len(q), 1))
        if not focal:
            zero = out.masks.sum() * 0
            return {"mask_focal": zero, "mask_dice": zero, "score": torch.stack(score).mean()}
        return {
            "mask_focal": torch.cat(focal).mean(),
            "mask_dice": torch.cat(dice).mean(),
            "score": torch.stack(score).mean(),
        }

    def loss_category(self, out: ModelOutput, batch: Batch, matches) -> dict[str, torch.Tensor]:
        logits = out.category_logits.float()
        if (batch.category < 0).all():
            return {"category": logits.sum() * 0}
        return {"category": F.cross_entropy(logits, batch.category, ignore_index=-1)}

    def loss_part_class(self, out: ModelOutput, batch: Batch, matches) -> dict[str, torch.Tensor]:
        target = _matched_parts(batch, "part_class", matches)
        losses = []
        for logits in (*out.aux_part_logits, out.part_logits):
            x = _gather(logits, matches).float()
            if (target >= 0).any():
                losses.append(F.cross_entropy(x, target, ignore_index=-1))
        if not losses:
            return {"part_class": out.part_logits.sum() * 0}
        return {"part_class": torch.stack(losses).mean()}

    def loss_motion(self, out: ModelOutput, batch: Batch, matches) -> dict[str, torch.Tensor]:
        """Joint type CE, unsigned-cosine axis, L1 origin (angular), L1 centre/span (limited)."""
        pred = {
            f: _gather(getattr(out, f), matches) for f in ("type_logits", "axis", "pivot", "limits")
        }
        return _motion_terms(pred, _true_motion(batch, matches))

    def loss_structure(self, out: ModelOutput, batch: Batch, matches) -> dict[str, torch.Tensor]:
        """CE of each matched query's parent among the Q queries and the root (index Q)."""
        Q = out.parent_logits.shape[1]
        logits, targets = [], []
        for b, (q, p) in enumerate(matches):
            query_of_part = torch.full((len(batch.parts[b].parent),), -1, dtype=torch.int64)
            query_of_part[p.cpu()] = q.cpu()
            parent = batch.parts[b].parent[p].cpu()
            target = torch.where(parent < 0, Q, query_of_part[parent.clamp_min(0)])
            logits.append(out.parent_logits[b, q].float())
            targets.append(target.to(out.parent_logits.device))
        x, t = torch.cat(logits), torch.cat(targets)
        keep = t >= 0
        if not keep.any():
            return {"structure": out.parent_logits.sum() * 0}
        x = x[keep].masked_fill(torch.isinf(x[keep]), -1e4)
        return {"structure": F.cross_entropy(x, t[keep])}


def _gather(x: torch.Tensor, matches) -> torch.Tensor:
    """Rows of the matched queries of every object, concatenated."""
    return torch.cat([x[b, q] for b, (q, _) in enumerate(matches)])


def _matched_parts(batch: Batch, field: str, matches) -> torch.Tensor:
    """``field`` of the matched parts of every object, concatenated."""
    return torch.cat([getattr(batch.parts[b], field)[p] for b, (_, p) in enumerate(matches)])


def _true_motion(batch: Batch, matches) -> dict[str, torch.Tensor]:
    """True ``joint_type``, ``axis``, ``pivot``, ``limits`` of the matched parts."""
    fields = ("joint_type", "axis", "pivot", "limits")
    return {field: _matched_parts(batch, field, matches) for field in fields}


def _motion_terms(pred: dict[str, torch.Tensor], true: dict[str, torch.Tensor]):
    """ℓ_motion of matched predictions ``type_logits``, ``axis``, ``pivot``,
    ``limits`` against the true ``joint_type``, ``axis``, ``pivot``, ``limits``."""
    jtype = true["joint_type"]
    zero = pred["axis"].sum() * 0
    values = {"type": F.cross_entropy(pred["type_logits"].float(), jtype)}
    movable = jtype != 0
    angular = (jtype == 1) | (jtype == 3)
    a_pred, a_true = pred["axis"].float(), true["axis"]
    cos = (F.normalize(a_pred, dim=-1) * F.normalize(a_true, dim=-1)).sum(-1)
    values["axis"] = (1 - cos.abs())[movable].mean() if movable.any() else zero
    # The axis loss is unsigned, but limits are signed along the axis: a
    # joint about -a moving over [-hi, -lo] is the joint about a over
    # [lo, hi]. Express the true limits along the predicted axis's sign,
    # so a drawer predicted with a flipped axis still opens outwards.
    flip = (cos.detach() < 0)[:, None]
    o_pred, o_true = pred["pivot"].float(), true["pivot"]
    values["origin"] = (o_pred - o_true).abs().sum(-1)[angular].mean() if angular.any() else zero
    lim_true = torch.where(flip, -true["limits"].flip(-1), true["limits"])
    limited = torch.isfinite(lim_true).all(-1) & movable
    if limited.any():
        lo, hi = lim_true[limited, 0], lim_true[limited, 1]
        target = torch.stack([(lo + hi) / 2, (hi - lo) / 2], dim=-1)
        values["limits"] = (pred["limits"].float()[limited] - target).abs().sum(-1).mean()
    else:
        values["limits"] = zero
    return values
