"""Mamba2 block: streaming step-by-step inference equals the full forward; configuration checks."""

from __future__ import annotations

import pytest
import torch

import surfclass.models.mamba as mamba
from surfclass.errors import ConfigError
from surfclass.models.mamba import Mamba2Block


@pytest.mark.parametrize(
    ("d_model", "d_state", "head_dim", "ngroups", "chunk_size", "length"),
    [(16, 8, 8, 1, 4, 13), (24, 16, 16, 3, 8, 20), (8, 4, 4, 2, 32, 5)],
)
def test_streaming_equals_forward(d_model, d_state, head_dim, ngroups, chunk_size, length) -> None:
    torch.manual_seed(0)
    block = Mamba2Block(d_model, d_state, head_dim, ngroups=ngroups, chunk_size=chunk_size).double()
    with torch.no_grad():  # random non-trivial conv bias / norm weight / D to exercise every term
        for p in (block.conv1d.bias, block.norm.weight, block.D):
            p.uniform_(0.5, 1.5)
    u = torch.randn(3, length, d_model, dtype=torch.float64)
    full = block(u)
    cache = block.allocate_cache(3)
    assert cache.conv.dtype == torch.float64 and cache.ssm.shape == (3, block.heads, head_dim, d_state)
    steps = []
    for t in range(length):
        out, cache = block.step(u[:, t], cache)
        steps.append(out)
    torch.testing.assert_close(torch.stack(steps, 1), full, atol=1e-8, rtol=0)
    torch.testing.assert_close(block.forward_last(u), full[:, -1], atol=1e-10, rtol=0)


def test_forward_is_causal() -> None:
    torch.manual_seed(0)
    block = Mamba2Block(16, head_dim=8, chunk_size=4).double()
    u = torch.randn(2, 12, 16, dtype=torch.float64)
    v = u.clone()
    v[:, 7:] = torch.randn(2, 5, 16, dtype=torch.float64)
    torch.testing.assert_close(block(u)[:, :7], block(v)[:, :7], atol=1e-12, rtol=0)


def test_block_layout() -> None:
    block = Mamba2Block(32, d_state=16, head_dim=16, ngroups=2)
    assert block.d_inner == 64 and block.heads == 4
    assert block.in_proj.out_features == 2 * 64 + 2 * 2 * 16 + 4
    assert block.conv1d.groups == block.conv_dim == 64 + 2 * 2 * 16
    assert block.conv1d.kernel_size == (4,)
    assert (-torch.exp(block.A_log) < 0).all()
    dt = torch.nn.functional.softplus(block.dt_bias)
    assert ((dt > 9e-4) & (dt < 0.11)).all()


def test_block_config_errors() -> None:
    with pytest.raises(ConfigError, match=r"d_model \* expand = 10 \* 2 = 20 must be divisible by head_dim=8"):
        Mamba2Block(10, head_dim=8)
    with pytest.raises(ConfigError, match=r"heads \(3\) must be divisible by ngroups=2"):
        Mamba2Block(24, head_dim=16, ngroups=2)
    with pytest.raises(ConfigError, match="d_state"):
        Mamba2Block(16, d_state=0)


def test_cpu_never_uses_the_fused_kernel(monkeypatch) -> None:
    def boom(*args, **kwargs):
        raise AssertionError("fused kernel called on CPU")

    monkeypatch.setattr(mamba, "_fused_scan", lambda: boom)
    Mamba2Block(16, head_dim=8)(torch.randn(1, 5, 16))
