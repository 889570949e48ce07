"""The composite loss L = L_seq + l1 L_coord + l2 L_valid + l3 L_cov + l4 L_len (paper Sec. III-D).

All terms are means over real (non-padding) step tokens whose loss counts (`learn`: all corpus
tokens; for dagger records the states off the expert path, pathformer.dagger). With raw logits z
and the legality mask M:
  L_seq   cross-entropy of the expert's next move under the MASKED softmax (what the decoder samples
          from: illegal moves are -inf, so probability is spent only among legal moves).
  L_coord -log of the masked probability of moves that stay on the ground-truth cell SET (an
          order-agnostic surrogate of coordinate precision/recall: a different order that stays on
          the expert's cells costs little here, leaving the order to L_seq).
  L_valid -log P_raw(legal): pushes the UNMASKED model to put its mass on legal moves, so the
          network itself learns adjacency/obstacles (measured by the no-mask ablation).
  L_cov   -log(1 - P_raw(TERMINAL)) on every non-final token: against early stopping (E1 truncation).
  L_len   smooth-L1 of the auxiliary head's remaining-steps estimate (normalised by 64): a sense of
          how far the goal is along the free space, which the detour decisions need. length_beta is
          the smooth-L1 transition in steps: the default 64 leaves errors of a few steps almost
          unpenalised (quadratic region); the value-head fine-tune uses 1 step, which the
          value-guided beam needs (it compares estimates of rival states one step apart).
"""
from __future__ import annotations

import dataclasses

import torch
import torch.nn.functional as F

from .lattice import TERMINAL
from .model import REMAINING_SCALE


@dataclasses.dataclass
class LossWeights:
    coord: float = 0.5
    valid: float = 0.1
    cov: float = 0.1
    length: float = 0.1
    length_beta: float = 64.0   # L_len smooth-L1 transition, in steps

    def to_dict(self):
        return dataclasses.asdict(self)


def _counted(batch):
    """[B, N] bool: the tokens whose loss counts (real tokens; of dagger records only `learn`)."""
    return batch["valid"] & batch["learn"] if "learn" in batch else batch["valid"]


def composite_loss(logits, remaining_pred, batch, w: LossWeights, value_target: str = "total",
                   turn_cost: float = 0.0):
    """value_target: the remaining head's target (ModelConfig.value_target): "total" = steps to
    the end of the task, "subgoal" = steps to the token's current sub-goal, plus turn_cost
    (ModelConfig.value_turn_cost) per change of direction the expert makes on the rest of the leg
    (tokens without that count, dagger states, are left out of L_len then)."""
    valid = _counted(batch)
    legal = batch["legal"]
    target = batch["target"]
    n = valid.sum().clamp(min=1)
    masked = logits.masked_fill(~legal, float("-inf"))
    logp = torch.log_softmax(masked, dim=-1)
    l_seq = -(logp.gather(-1, target[..., None]).squeeze(-1) * valid).sum() / n
    onpath = batch["onpath"] & legal
    l_coord = -(torch.logsumexp(logp.masked_fill(~onpath, float("-inf")), dim=-1) * valid).sum() / n
    raw = torch.log_softmax(logits, dim=-1)
    l_valid = -(torch.logsumexp(raw.masked_fill(~legal, float("-inf")), dim=-1) * valid).sum() / n
    nonfinal = valid & (target != TERMINAL)
    p_term = raw[..., TERMINAL].exp().clamp(max=1 - 1e-6)
    l_cov = -(torch.log1p(-p_term) * nonfinal).sum() / nonfinal.sum().clamp(min=1)
    r_target = batch["to_goal"] if value_target == "subgoal" else batch["remaining"]
    len_valid = _counted(batch)
    n_len = len_valid.sum().clamp(min=1)
    if turn_cost > 0.0:
        known = ~torch.isnan(batch["turns_to_goal"])
        r_target = torch.where(known, r_target + turn_cost * batch["turns_to_goal"], torch.zeros_like(r_target))
        len_valid = len_valid & known
        n_len = len_valid.sum().clamp(min=1)
    l_len = (F.smooth_l1_loss(remaining_pred, r_target / REMAINING_SCALE, reduction="none",
                             beta=w.length_beta / REMAINING_SCALE) * len_valid).sum() / n_len
    total = l_seq + w.coord * l_coord + w.valid * l_valid + w.cov * l_cov + w.length * l_len
    with torch.no_grad():
        acc = ((masked.argmax(-1) == target) & valid).sum().float() / n
    return total, {"loss": total.item(), "seq": l_seq.item(), "coord": l_coord.item(),
                   "valid": l_valid.item(), "cov": l_cov.item(), "len": l_len.item(), "acc": acc.item()}

