"""Parity of the chunked SSD scan, the one-step recurrence and the naive loop (float64)."""

from __future__ import annotations

import pytest
import torch

from surfclass.models.ssd import segsum, ssd_chunked, ssd_final_state, ssd_reference, ssd_step

CASES = [  # (length, chunk_size, heads, groups)
    (37, 16, 4, 2),
    (5, 8, 3, 1),
    (64, 16, 4, 2),
    (64, 16, 3, 1),
    (1, 4, 2, 2),
    (17, 1, 2, 1),
    (30, 64, 4, 4),
]


def _inputs(length: int, heads: int, groups: int, seed: int = 0, batch: int = 2, head_dim: int = 3, state: int = 5):
    g = torch.Generator().manual_seed(seed)
    kw = {"generator": g, "dtype": torch.float64}
    x = torch.randn(batch, length, heads, head_dim, **kw)
    dt = torch.rand(batch, length, heads, **kw) * 0.5 + 0.01
    A = -(torch.rand(heads, **kw) * 2 + 0.1)
    B = torch.randn(batch, length, groups, state, **kw)
    C = torch.randn(batch, length, groups, state, **kw)
    s0 = torch.randn(batch, heads, head_dim, state, **kw)
    return x, dt, A, B, C, s0


@pytest.mark.parametrize(("length", "chunk", "heads", "groups"), CASES)
@pytest.mark.parametrize("with_initial", [False, True])
def test_chunked_matches_reference(length: int, chunk: int, heads: int, groups: int, with_initial: bool) -> None:
    x, dt, A, B, C, s0 = _inputs(length, heads, groups)
    s0 = s0 if with_initial else None
    y, final = ssd_chunked(x, dt, A, B, C, chunk, initial_state=s0)
    y_ref, final_ref = ssd_reference(x, dt, A, B, C, initial_state=s0)
    assert y.shape == x.shape and final.shape == (2, heads, 3, 5)
    assert (y - y_ref).abs().max() < 1e-10
    assert (final - final_ref).abs().max() < 1e-10


@pytest.mark.parametrize(("length", "chunk", "heads", "groups"), CASES)
@pytest.mark.parametrize("with_initial", [False, True])
def test_final_state_matches_reference(length: int, chunk: int, heads: int, groups: int, with_initial: bool) -> None:
    x, dt, A, B, C, s0 = _inputs(length, heads, groups, seed=1)
    s0 = s0 if with_initial else None
    _, final_ref = ssd_reference(x, dt, A, B, C, initial_state=s0)
    assert (ssd_final_state(x, dt, A, B, initial_state=s0) - final_ref).abs().max() < 1e-10


def test_reference_matches_quadratic_form() -> None:
    """Check the reference itself: y_t = sum_{s<=t} (C_t·B_s) exp(sum_{k=s+1..t} dt_k A) dt_s x_s."""
    x, dt, A, B, C, _ = _inputs(9, 1, 1, batch=1)
    y_ref, _ = ssd_reference(x, dt, A, B, C)
    a = (dt[0, :, 0] * A[0]).cumsum(0)
    for t in range(9):
        expected = sum(
            (C[0, t, 0] @ B[0, s, 0]) * torch.exp(a[t] - a[s]) * dt[0, s, 0] * x[0, s, 0] for s in range(t + 1)
        )
        assert torch.allclose(y_ref[0, t, 0], expected, atol=1e-12)


@pytest.mark.parametrize(("heads", "groups"), [(4, 2), (3, 1)])
def test_step_loop_matches_reference(heads: int, groups: int) -> None:
    x, dt, A, B, C, s0 = _inputs(23, heads, groups)
    y_ref, final_ref = ssd_reference(x, dt, A, B, C, initial_state=s0)
    state = s0
    for t in range(x.shape[1]):
        y_t, state = ssd_step(state, x[:, t], dt[:, t], A, B[:, t], C[:, t])
        assert (y_t - y_ref[:, t]).abs().max() < 1e-10
    assert (state - final_ref).abs().max() < 1e-10


def test_padding_leaves_state_unchanged() -> None:
    """The final state after L steps does not depend on how much padding the chunking adds."""
    x, dt, A, B, C, s0 = _inputs(21, 2, 1)
    finals = [ssd_chunked(x, dt, A, B, C, chunk, s0)[1] for chunk in (3, 7, 8, 16, 32)]
    assert all((f - finals[0]).abs().max() < 1e-12 for f in finals)


def test_chunked_split_equals_whole() -> None:
    """Running two halves with the state handed over equals one run (streaming by chunks)."""
    x, dt, A, B, C, s0 = _inputs(40, 4, 2)
    y, final = ssd_chunked(x, dt, A, B, C, 8, s0)
    y1, mid = ssd_chunked(x[:, :19], dt[:, :19], A, B[:, :19], C[:, :19], 8, s0)
    y2, end = ssd_chunked(x[:, 19:], dt[:, 19:], A, B[:, 19:], C[:, 19:], 8, mid)
    assert (torch.cat([y1, y2], 1) - y).abs().max() < 1e-10
    assert (end - final).abs().max() < 1e-10


def test_segsum() -> None:
    a = torch.tensor([1.0, 2.0, 3.0], dtype=torch.float64)
    inf = float("inf")
    expected = torch.tensor([[0.0, -inf, -inf], [2.0, 0.0, -inf], [5.0, 3.0, 0.0]], dtype=torch.float64)
    assert torch.equal(segsum(a), expected)


def test_gradients_are_finite() -> None:
    x, dt, A, B, C, s0 = (t.float().requires_grad_() for t in _inputs(37, 4, 2))
    y, final = ssd_chunked(x, dt, A, B, C, 16, s0)
    (y.square().sum() + final.sum()).backward()
    for t in (x, dt, A, B, C, s0):
        assert t.grad is not None and torch.isfinite(t.grad).all()


def test_float32_close_to_reference() -> None:
    x, dt, A, B, C, s0 = (t.float() for t in _inputs(37, 4, 2))
    y, final = ssd_chunked(x, dt, A, B, C, 16, s0)
    y_ref, final_ref = ssd_reference(x, dt, A, B, C, s0)
    assert y.dtype == torch.float32
    torch.testing.assert_close(y, y_ref, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(final, final_ref, atol=1e-4, rtol=1e-4)


def test_shape_errors() -> None:
    x, dt, A, B, C, _ = _inputs(8, 3, 1)
    with pytest.raises(ValueError, match="divisible by groups"):
        ssd_chunked(x, dt, A, B.expand(-1, -1, 2, -1), C.expand(-1, -1, 2, -1), 4)
    with pytest.raises(ValueError, match="dt must be"):
        ssd_chunked(x, dt[:, :4], A, B, C, 4)
    with pytest.raises(ValueError, match="chunk_size"):
        ssd_chunked(x, dt, A, B, C, 0)
