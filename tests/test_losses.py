"""The training objective (eqs. 25-33) on a hand-made batch whose every term was worked out by
hand, plus a plain-loop rendering of the equations on random batches."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from uav_coverage_core.features.onnx_io import MASKED_Q
from uav_coverage_tools.learning.losses import LossConfig, student_loss


def hand_batch():
    """Row 0: targets 80, 50, 20 (scaled .8 .5 .2), stay = candidate 1, coverage 50%.
    Row 1: targets 30, 90 and one padded candidate, stay = candidate 0, coverage 97%."""
    pred = torch.tensor([[0.6, 0.55, 0.1], [0.4, 0.7, MASKED_Q]], requires_grad=True)
    targets = torch.tensor([[80.0, 50.0, 20.0], [30.0, 90.0, 0.0]])
    mask = torch.tensor([[True, True, True], [True, True, False]])
    return pred, targets, mask, torch.tensor([1, 0]), torch.tensor([0.5, 0.97])


def test_each_term_on_a_hand_made_batch():
    pred, t, mask, stay, cov = hand_batch()
    terms = student_loss(pred, t, mask, stay, cov, LossConfig(1.0, 2.0, 0.5))
    out = {k: float(v.detach()) for k, v in terms.items()}
    s0, s1 = math.sqrt(0.06), 0.3                       # population std of the scaled targets
    # eq. 26: ((.04 + .0025 + .01)(1 + s0) + (.01 + .04)(1 + s1)) / 5 valid entries
    mse = ((0.0525) * (1 + s0) + 0.05 * (1 + s1)) / 5
    # eqs. 27-31: row 0 delta .05(1+s0); pairs (a*=0, 1) gap .3 w .6 hinge delta - .05,
    # (0, 2) gap .6 w 1.2 hinge 0; row 1 delta .065, pair (a*=1, 0) gap .6 hinge 0; M = 3
    d0 = 0.05 * (1 + s0)
    rank = 0.6 * (d0 - 0.05) / 3
    # eq. 33: row 0 low coverage, a* != stay: max(0, .55 - .3); row 1 coverage >= 95%
    stay_term = 0.25 / 2
    assert out["mse"] == pytest.approx(mse, rel=1e-6)
    assert out["rank"] == pytest.approx(rank, rel=1e-5)
    assert out["stay"] == pytest.approx(stay_term, rel=1e-6)
    assert out["loss"] == pytest.approx(mse + 2 * rank + 0.5 * stay_term, rel=1e-5)
    terms["loss"].backward()
    assert torch.isfinite(pred.grad).all() and pred.grad[1, 2] == 0   # padding gets no grad


def test_ranking_needs_a_clear_preference_and_m_can_be_zero():
    # gaps of 2 teacher points (.02) are below the margin delta_i ~ .05: no pair, L_Rank = 0
    pred = torch.tensor([[0.1, 0.9, 0.5]])
    t = torch.tensor([[50.0, 48.0, 49.0]])
    out = student_loss(pred, t, torch.ones(1, 3, dtype=torch.bool), torch.tensor([-1]),
                       torch.tensor([0.2]))
    assert float(out["rank"]) == 0.0 and float(out["stay"]) == 0.0    # no stay candidate
    # the stay penalty skips a row whose best action is the stay
    out = student_loss(torch.tensor([[0.9, 0.2]]), torch.tensor([[90.0, 10.0]]),
                       torch.ones(1, 2, dtype=torch.bool), torch.tensor([0]),
                       torch.tensor([0.1]))
    assert float(out["stay"]) == 0.0
    # the largest gap, 1.0 (100 points), weighs min(1/0.5, 2) = 2; sigma .5; the student has
    # the order reversed by .5, so the hinge is delta + .5
    out = student_loss(torch.tensor([[0.0, 0.5]]), torch.tensor([[100.0, 0.0]]),
                       torch.ones(1, 2, dtype=torch.bool), torch.tensor([-1]),
                       torch.tensor([0.99]))
    assert float(out["rank"]) == pytest.approx(2.0 * (0.05 * 1.5 + 0.5), rel=1e-6)


def test_a_smaller_rank_margin_ranks_near_ties():
    """train --rank-margin: gaps of 2 teacher points are left out at the paper's 0.05 and
    ranked at 0.01 (the student reversed them: a positive hinge)."""
    pred = torch.tensor([[0.1, 0.9, 0.5]])
    t = torch.tensor([[50.0, 48.0, 49.0]])
    args = (torch.ones(1, 3, dtype=torch.bool), torch.tensor([-1]), torch.tensor([0.2]))
    assert float(student_loss(pred, t, *args, LossConfig(delta0=0.05))["rank"]) == 0.0
    near = float(student_loss(pred, t, *args, LossConfig(delta0=0.01))["rank"])
    sigma = float(torch.tensor([0.50, 0.48, 0.49]).std(unbiased=False))
    d = 0.01 * (1 + sigma)           # pairs (0, 1) gap .02 w .04, (0, 2) gap .01 < d: left out
    assert near == pytest.approx(0.04 * (d + 0.8), rel=1e-5)


def test_rank_margin_is_checked_and_reaches_the_loss(tmp_path):
    from uav_coverage_tools.learning.config import TrainArgs

    with pytest.raises(ValueError, match="rank_margin"):
        TrainArgs(data=str(tmp_path), out=str(tmp_path / "run"), rank_margin=-0.01).validate()
    assert TrainArgs(data=str(tmp_path), out=str(tmp_path / "run")).rank_margin == 0.05


def test_the_choice_term_puts_the_pick_on_the_teachers_best_moves():
    """train --lambda-choice: -log softmax(Qhat / 0.02) of the teacher's best moves (all of a
    tie), added to eq. 25 only when its weight is > 0."""
    pred = torch.tensor([[0.5, 0.47, 0.1], [0.2, 0.2, 0.9]])
    t = torch.tensor([[100.0, 97.0, 0.0], [90.0, 90.0, 10.0]])
    mask = torch.tensor([[True, True, True], [True, True, True]])
    args = (mask, torch.tensor([-1, -1]), torch.tensor([0.2, 0.2]))
    off = student_loss(pred, t, *args)
    on = student_loss(pred, t, *args, LossConfig(lambda_choice=0.5))
    row0 = math.log(1 + math.exp(-1.5) + math.exp(-20.0))       # logits 25, 23.5, 5
    row1 = math.log(1 + 1 + math.exp(35.0)) - math.log(2)       # the best are a tie: 0 and 1
    assert float(off["choice"]) == 0.0
    assert float(on["choice"]) == pytest.approx((row0 + row1) / 2, rel=1e-5)
    assert float(on["loss"]) == pytest.approx(float(off["loss"]) + 0.5 * float(on["choice"]),
                                              rel=1e-6)
    # a padded candidate takes no share of the softmax
    pad = student_loss(pred[:1], t[:1], torch.tensor([[True, True, False]]), torch.tensor([-1]),
                       torch.tensor([0.2]), LossConfig(lambda_choice=1.0))
    assert float(pad["choice"]) == pytest.approx(math.log(1 + math.exp(-1.5)), rel=1e-5)


def test_rows_without_valid_candidates_are_refused():
    with pytest.raises(ValueError, match="valid candidate"):
        student_loss(torch.zeros(2, 2), torch.zeros(2, 2),
                     torch.tensor([[True, False], [False, False]]), torch.tensor([0, 0]),
                     torch.tensor([0.5, 0.5]))


def _loop_reference(pred, t, mask, stay, cov, cfg):
    """The equations written as plain loops over states and actions."""
    num = den = rank_sum = 0.0
    m = 0
    stay_sum = 0.0
    for i in range(len(pred)):
        valid = [a for a in range(len(pred[i])) if mask[i][a]]
        q = {a: t[i][a] / 100 for a in valid}
        mean = sum(q.values()) / len(q)
        sigma = math.sqrt(sum((v - mean) ** 2 for v in q.values()) / len(q))
        best = max(valid, key=lambda a: (q[a], -a))
        for a in valid:
            num += (1 + sigma) * (pred[i][a] - q[a]) ** 2
            den += 1
        delta = cfg.delta0 * (1 + sigma)
        for a in valid:
            if a != best and q[best] - q[a] > delta:
                w = min(abs(q[best] - q[a]) / 0.5, 2.0)
                rank_sum += w * max(0.0, delta - (pred[i][best] - pred[i][a]))
                m += 1
        if stay[i] >= 0 and cov[i] < 0.95 and best != stay[i]:
            stay_sum += max(0.0, pred[i][stay[i]] - 0.3)
    return num / den, (rank_sum / m if m else 0.0), stay_sum / len(pred)


def test_matches_a_loop_rendering_of_the_equations():
    rng = np.random.default_rng(0)
    cfg = LossConfig()
    for _ in range(5):
        b, k = 4, 9
        mask = rng.random((b, k)) < 0.8
        mask[:, 0] = True
        t = np.round(rng.random((b, k)) * 100)
        pred = rng.random((b, k))
        stay = rng.integers(-1, k, b)
        stay = np.where((stay >= 0) & ~mask[np.arange(b), np.maximum(stay, 0)], -1, stay)
        cov = rng.random(b)
        out = student_loss(torch.tensor(pred), torch.tensor(t), torch.tensor(mask),
                           torch.tensor(stay), torch.tensor(cov), cfg)
        mse, rank, st = _loop_reference(pred.tolist(), t.tolist(), mask.tolist(),
                                        stay.tolist(), cov.tolist(), cfg)
        assert float(out["mse"]) == pytest.approx(mse, rel=1e-9)
        assert float(out["rank"]) == pytest.approx(rank, rel=1e-9, abs=1e-12)
        assert float(out["stay"]) == pytest.approx(st, rel=1e-9, abs=1e-12)
