"""The student network: the dense GATv2 layer against PyTorch Geometric's ``GATv2Conv``, the
network on variable N, K and G, its masking (padding changes nothing), and learning."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from uav_coverage_core.features import collate, encode
from uav_coverage_core.features.onnx_io import INPUT_NAMES, MASKED_Q
from uav_coverage_tools.learning.export import example_inputs
from uav_coverage_tools.learning.gatv2 import DenseGATv2
from uav_coverage_tools.learning.losses import student_loss
from uav_coverage_tools.learning.model import (ModelConfig, StudentNet, batch_tensors,
                                              count_parameters)
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.world import World

torch.set_num_threads(1)


def _full_edges(n: int) -> torch.Tensor:
    src, dst = zip(*[(j, i) for i in range(n) for j in range(n) if i != j]) if n > 1 else ((), ())
    return torch.tensor([src, dst], dtype=torch.long).reshape(2, -1)


@pytest.mark.parametrize("concat", [True, False])
def test_dense_gatv2_equals_pyg_gatv2conv(concat):
    from torch_geometric.nn import GATv2Conv

    torch.manual_seed(0)
    ref = GATv2Conv(8, 16, heads=4, concat=concat, add_self_loops=True)
    with torch.no_grad():
        ref.bias.normal_()                       # a non-zero bias: it must be copied too
    mine = DenseGATv2(8, 16, heads=4, concat=concat)
    missing, unexpected = mine.load_state_dict(ref.state_dict(), strict=False)
    assert not unexpected and not missing
    b, n = 3, 6
    x = torch.randn(b, n, 8)
    valid = [6, 1, 4]                            # per sample: a lone UAV included
    mask = torch.arange(n)[None, :] < torch.tensor(valid)[:, None]
    with torch.no_grad():
        out = mine(x, mask)
        for i, v in enumerate(valid):
            expect = ref(x[i, :v], _full_edges(v))
            torch.testing.assert_close(out[i, :v], expect, atol=1e-6, rtol=1e-5)
            assert (out[i, v:] == 0).all()       # padded nodes give zeros


def _inputs(b, n, k, g, seed):
    return dict(zip(INPUT_NAMES, example_inputs(b, n, k, g, seed=seed)))


@pytest.mark.parametrize("b,n,k,g", [(1, 1, 1, 8), (3, 5, 9, 20), (2, 8, 49, 35)])
def test_network_handles_variable_agents_actions_and_grid(b, n, k, g):
    torch.manual_seed(1)
    net = StudentNet().eval()
    x = _inputs(b, n, k, g, seed=b + n + k + g)
    with torch.no_grad():
        q = net(**x)
    assert q.shape == (b, k) and torch.isfinite(q).all()
    assert (q[~x["action_mask"]] == MASKED_Q).all()
    assert (q[x["action_mask"]] > MASKED_Q / 10).all()


def test_padding_agents_and_actions_leaves_q_unchanged():
    """A sample's Q does not depend on how many padded agents or candidates it carries."""
    torch.manual_seed(2)
    net = StudentNet().eval()
    x = _inputs(1, 4, 7, 12, seed=3)
    x["agent_mask"][:] = True
    x["action_mask"][:] = True
    padded = {k: v.clone() for k, v in x.items()}
    for name, extra in (("agents", 3), ("actions", 5)):
        pad = torch.randn(1, extra, padded[name].shape[-1])       # junk behind the mask
        padded[name] = torch.cat([padded[name], pad], 1)
        padded[name[:-1] + "_mask"] = torch.cat(
            [padded[name[:-1] + "_mask"], torch.zeros(1, extra, dtype=torch.bool)], 1)
    with torch.no_grad():
        q, qp = net(**x), net(**padded)
    torch.testing.assert_close(qp[:, :7], q, atol=1e-6, rtol=1e-5)
    # and the validity mask matters: unmasking the junk agents changes the values
    padded["agent_mask"][:] = True
    with torch.no_grad():
        assert not torch.allclose(net(**padded)[:, :7], q, atol=1e-4)


def test_architecture_sizes():
    net = StudentNet(ModelConfig())
    convs = [m for m in net.cnn if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [64, 128, 256]
    assert sum(isinstance(m, torch.nn.BatchNorm2d) for m in net.cnn) == 3
    assert sum(isinstance(m, torch.nn.MaxPool2d) for m in net.cnn) == 3
    linears = [m for m in net.head if isinstance(m, torch.nn.Linear)]
    assert len(linears) == 4 and linears[0].in_features == 3 * 64 + 15
    assert count_parameters(net) * 4 < 3_000_000          # float32 weights fit the 3 MB file
    with pytest.raises(ValueError, match="divide"):
        ModelConfig(d=66)


def test_network_learns_teacher_ranking_on_real_features():
    """A few AdamW steps on encoded states with a teacher that prefers coverage gain lower the
    loss and make the network's best candidate the teacher's on most states."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    feats, targets = [], []
    for s in range(8):
        world = World(Scenario(f"l{s}", s, 10, 10, (UavSpec(0, 1), UavSpec(1, 2))))
        for _ in range(int(rng.integers(0, 4))):
            world.apply({i: world.actions(i)[int(rng.integers(len(world.actions(i))))]
                         for i in world.decision_order()})
        snap = world.snapshot()
        for u in snap.order:
            f = encode(snap, u, {})
            feats.append(f)
            targets.append(np.clip(100 * f.actions[:, 9] + 5 * f.actions[:, 0], 0, 100))
    batch = collate(feats, targets)
    x = batch_tensors(batch)
    t = torch.from_numpy(batch.targets)
    stay, cov = torch.from_numpy(batch.stay_index), torch.from_numpy(batch.coverage)
    net = StudentNet(ModelConfig(dropout=0.0))
    opt = torch.optim.AdamW(net.parameters(), lr=3e-3, weight_decay=1e-5)
    first = None
    for _ in range(60):
        loss = student_loss(net(**x), t, x["action_mask"], stay, cov)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        first = float(loss.detach()) if first is None else first
    net.eval()
    with torch.no_grad():
        q = net(**x)
        final = float(student_loss(q, t, x["action_mask"], stay, cov)["loss"])
    assert final < 0.5 * first
    agree = (q.argmax(1) == torch.where(x["action_mask"], t, -1.0).argmax(1)).float().mean()
    assert agree >= 0.6
