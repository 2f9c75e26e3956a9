"""The student's training objective: the paper's eqs. 25-33, exactly.

All Q here are on the network's scale: teacher targets in [0, 100] are divided by
``onnx_io.Q_SCALE`` first (so 0.05 is 5 teacher points). Per state i of a batch of B:
``sigma_i`` is the (population) standard deviation of its scaled targets over its valid
candidates; ``a*_i`` its best target (the first one on ties, as ``argmax``).

- eq. 26 ``L_MSE = sum_i sum_a m_ia (1 + sigma_i) (Qhat_ia - Q_ia)^2 / sum_i sum_a m_ia``;
- eqs. 27-31 ``delta_i = delta_0 (1 + sigma_i)``; for each valid a != a*_i with
  ``Q_ia* - Q_ia > delta_i``: ``w_ia max(0, delta_i - (Qhat_ia* - Qhat_ia))`` with
  ``w_ia = min(|Q_ia* - Q_ia| / 0.5, 2)``; ``L_Rank`` is their mean over the M such pairs
  (0 when M = 0);
- eqs. 32-33 ``L_Stay = (1/B) sum_i 1(c_i < 0.95 and a*_i != stay) max(0, Qhat_i,stay - 0.3)``
  (rows without a stay candidate add 0);
- eq. 25 ``L = lambda_MSE L_MSE + lambda_Rank L_Rank + lambda_Stay L_Stay``;
- beyond the paper, off by default (``lambda_choice`` 0): ``+ lambda_Choice L_Choice``, ``L_Choice
  = (1/B) sum_i -log sum_{a in A*_i} softmax_a(Qhat_i / T)`` over the valid candidates, ``A*_i``
  the candidates whose target is the best (within 1e-6): the network's pick as a softmax of
  temperature T (``choice_temperature``, scaled Q), taught to land on the teacher's best move
  however close the runner-up (the ranking margin leaves near-ties to the MSE).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from uav_coverage_core.features.onnx_io import Q_SCALE


@dataclass(frozen=True)
class LossConfig:
    """Weights and constants of the objective (the paper's values by default).

    lambda_mse, lambda_rank, lambda_stay: the weights of eq. 25.
    delta0: the base ranking margin of eq. 27 (scaled Q).
    weight_scale, weight_cap: eq. 30's ``min(|dQ| / weight_scale, weight_cap)``.
    low_coverage: c_i below this counts as low coverage (eq. 32), fraction in [0, 1].
    stay_cap: eq. 33's allowed stay value (scaled Q).
    lambda_choice, choice_temperature: the weight and softmax temperature (scaled Q) of the
        choice term (not the paper's; 0: off).
    """

    lambda_mse: float = 1.0
    lambda_rank: float = 1.0
    lambda_stay: float = 1.0
    delta0: float = 0.05
    weight_scale: float = 0.5
    weight_cap: float = 2.0
    low_coverage: float = 0.95
    stay_cap: float = 0.3
    lambda_choice: float = 0.0
    choice_temperature: float = 0.02


def scale_targets(targets: torch.Tensor) -> torch.Tensor:
    """Teacher Q [0, 100] -> network scale [0, 1]."""
    return targets / Q_SCALE


def target_stats(q: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(sigma (B,), best (B,))``: population std of the scaled targets ``q`` over the valid
    candidates and the index of the best one (first on ties)."""
    m = mask.to(q.dtype)
    n = m.sum(dim=1).clamp(min=1.0)
    mean = (q * m).sum(dim=1) / n
    sigma = torch.sqrt((((q - mean[:, None]) ** 2) * m).sum(dim=1) / n)
    best = torch.where(mask, q, torch.full_like(q, -torch.inf)).argmax(dim=1)
    return sigma, best


def mse_loss(pred: torch.Tensor, q: torch.Tensor, mask: torch.Tensor,
             sigma: torch.Tensor) -> torch.Tensor:
    """Eq. 26 on scaled targets ``q``."""
    m = mask.to(pred.dtype)
    err = torch.where(mask, pred - q, torch.zeros_like(pred)) ** 2
    return ((1.0 + sigma[:, None]) * err * m).sum() / m.sum().clamp(min=1.0)


def rank_loss(pred: torch.Tensor, q: torch.Tensor, mask: torch.Tensor, sigma: torch.Tensor,
              best: torch.Tensor, cfg: LossConfig = LossConfig()) -> torch.Tensor:
    """Eqs. 27-31 on scaled targets ``q``."""
    delta = cfg.delta0 * (1.0 + sigma)                                  # (B,)
    q_best = q.gather(1, best[:, None])                                 # (B, 1)
    p_best = pred.gather(1, best[:, None])
    gap = q_best - q                                                    # (B, K)
    others = torch.ones_like(mask)
    others.scatter_(1, best[:, None], False)
    pair = mask & others & (gap > delta[:, None])
    w = torch.clamp(gap.abs() / cfg.weight_scale, max=cfg.weight_cap)
    diff = torch.where(pair, p_best - pred, torch.zeros_like(pred))
    hinge = torch.relu(delta[:, None] - diff)
    terms = torch.where(pair, w * hinge, torch.zeros_like(pred))
    return terms.sum() / pair.sum().clamp(min=1).to(pred.dtype)


def stay_loss(pred: torch.Tensor, best: torch.Tensor, stay_index: torch.Tensor,
              coverage: torch.Tensor, cfg: LossConfig = LossConfig()) -> torch.Tensor:
    """Eqs. 32-33. ``stay_index`` (B,) int, -1 where the row has no stay candidate;
    ``coverage`` (B,) in [0, 1]."""
    has = stay_index >= 0
    idx = stay_index.clamp(min=0)[:, None]
    p_stay = pred.gather(1, idx).squeeze(1)
    active = has & (coverage < cfg.low_coverage) & (best != stay_index)
    pen = torch.relu(torch.where(active, p_stay, torch.zeros_like(p_stay)) - cfg.stay_cap)
    return torch.where(active, pen, torch.zeros_like(pen)).sum() / pred.shape[0]


def choice_loss(pred: torch.Tensor, q: torch.Tensor, mask: torch.Tensor,
                cfg: LossConfig = LossConfig()) -> torch.Tensor:
    """The choice term on scaled targets ``q``: the mean over rows of -log of the probability
    softmax(pred / T) over the valid candidates puts on the teacher's best ones."""
    neg = torch.full_like(pred, -torch.inf)
    logits = torch.where(mask, pred / cfg.choice_temperature, neg)
    best = torch.where(mask, q, neg).max(dim=1, keepdim=True).values
    is_best = mask & (q >= best - 1e-6)
    picked = torch.logsumexp(torch.where(is_best, logits, neg), dim=1)
    return (torch.logsumexp(logits, dim=1) - picked).mean()


def student_loss(pred: torch.Tensor, targets: torch.Tensor, mask: torch.Tensor,
                 stay_index: torch.Tensor, coverage: torch.Tensor,
                 cfg: LossConfig = LossConfig()) -> dict[str, torch.Tensor]:
    """The whole objective. ``pred`` (B, K) network outputs (scaled Q), ``targets`` (B, K)
    teacher Q in [0, 100], ``mask`` (B, K) bool valid candidates (each row needs one).
    Returns ``{"loss", "mse", "rank", "stay", "choice"}`` (the loss of eq. 25, with the choice
    term when ``lambda_choice`` > 0, and its terms; ``choice`` is 0 when it is off)."""
    if not bool(mask.any(dim=1).all()):
        raise ValueError("every row of the batch needs at least one valid candidate")
    q = scale_targets(targets.to(pred.dtype))
    sigma, best = target_stats(q, mask)
    mse = mse_loss(pred, q, mask, sigma)
    rank = rank_loss(pred, q, mask, sigma, best, cfg)
    stay = stay_loss(pred, best, stay_index, coverage.to(pred.dtype), cfg)
    total = cfg.lambda_mse * mse + cfg.lambda_rank * rank + cfg.lambda_stay * stay
    choice = torch.zeros_like(mse)
    if cfg.lambda_choice > 0:
        choice = choice_loss(pred, q, mask, cfg)
        total = total + cfg.lambda_choice * choice
    return {"loss": total, "mse": mse, "rank": rank, "stay": stay, "choice": choice}
