"""Mamba2's SSD (state-space duality; Dao & Gu 2024, "Transformers are SSMs") in plain PyTorch.

Per head h, with state S_t of shape (head_dim, state_dim), the scalar-decay selective SSM is

    S_t = exp(dt_t * A) * S_{t-1} + dt_t * x_t ⊗ B_t        y_t = S_t · C_t

Shapes: x (batch, length, heads, head_dim); dt (batch, length, heads), positive (already softplus'ed);
A (heads,), negative; B, C (batch, length, groups, state_dim), head h reading group h // (heads // groups);
states (batch, heads, head_dim, state_dim). `ssd_chunked` computes the same thing as the loop
`ssd_reference`, block by block: a masked quadratic ("attention") form inside each chunk and a
recurrence over the chunk boundary states.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def _check(x: Tensor, dt: Tensor, A: Tensor, B: Tensor, C: Tensor) -> None:
    batch, length, heads, _ = x.shape
    if dt.shape != (batch, length, heads) or A.shape != (heads,):
        expected = f"dt must be {(batch, length, heads)} and A {(heads,)}"
        raise ValueError(f"{expected}; got {tuple(dt.shape)} and {tuple(A.shape)}")
    if B.shape != C.shape or B.shape[:2] != (batch, length) or B.ndim != 4:
        raise ValueError(f"B and C must be (batch, length, groups, state_dim); got {tuple(B.shape)}, {tuple(C.shape)}")
    if heads % B.shape[2]:
        raise ValueError(f"heads ({heads}) must be divisible by groups ({B.shape[2]})")


def _per_head(B: Tensor, heads: int) -> Tensor:
    """Repeat the groups axis (dim 2 or -2) so that head h reads group h // (heads // groups)."""
    return B.repeat_interleave(heads // B.shape[-2], dim=-2)


def segsum(a: Tensor) -> Tensor:
    """(..., T) → (..., T, T) with out[..., i, j] = a[j+1] + ... + a[i] for i >= j and -inf above the diagonal.

    Built by a masked cumulative sum (not a difference of cumsums), which is exact on the diagonal
    and numerically stable; exp(segsum(a)) is the lower-triangular decay matrix.
    """
    T = a.shape[-1]
    strict = torch.tril(torch.ones(T, T, dtype=torch.bool, device=a.device), diagonal=-1)
    out = a[..., :, None].expand(*a.shape, T).masked_fill(~strict, 0).cumsum(dim=-2)
    lower = torch.tril(torch.ones(T, T, dtype=torch.bool, device=a.device))
    return out.masked_fill(~lower, -torch.inf)


def ssd_chunked(
    x: Tensor, dt: Tensor, A: Tensor, B: Tensor, C: Tensor, chunk_size: int, initial_state: Tensor | None = None
) -> tuple[Tensor, Tensor]:
    """Chunked SSD scan → (y (batch, length, heads, head_dim), final_state (batch, heads, head_dim, state_dim)).

    Lengths that are not a multiple of `chunk_size` are padded with dt = 0 steps (decay 1, no input),
    which leave the state unchanged, and the padded outputs are cut.
    """
    _check(x, dt, A, B, C)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    batch, length, heads, head_dim = x.shape
    chunk_size = min(chunk_size, max(length, 1))  # a sequence shorter than a chunk needs no padding
    pad = -length % chunk_size
    if pad:
        x, B, C = (F.pad(t, (0, 0, 0, 0, 0, pad)) for t in (x, B, C))
        dt = F.pad(dt, (0, 0, 0, pad))
    chunks = (length + pad) // chunk_size
    B, C = _per_head(B, heads), _per_head(C, heads)

    def split(t: Tensor) -> Tensor:  # (batch, L, ...) -> (batch, chunks, chunk_size, ...)
        return t.reshape(batch, chunks, chunk_size, *t.shape[2:])

    xdt = split(x * dt[..., None])  # b c l h p
    B, C = split(B), split(C)  # b c l h n
    a = split(dt * A).permute(0, 3, 1, 2)  # b h c l, log-decay per step
    a_cum = a.cumsum(dim=-1)

    # 1. Inside each chunk: y_i = sum_{j<=i} (C_i·B_j) exp(a_{j+1}+...+a_i) dt_j x_j.
    scores = torch.einsum("bclhn,bcshn->bhcls", C, B) * torch.exp(segsum(a))
    y_diag = torch.einsum("bhcls,bcshp->bclhp", scores, xdt)

    # 2. State contributed by each chunk alone, at its end.
    decay_to_end = torch.exp(a_cum[..., -1:] - a_cum)  # b h c l
    chunk_states = torch.einsum("bclhn,bhcl,bclhp->bchpn", B, decay_to_end, xdt)

    # 3. Pass states across chunk boundaries: entering state of chunk c and the final state.
    if initial_state is None:
        initial_state = x.new_zeros(batch, heads, head_dim, B.shape[-1])
    chunk_states = torch.cat([initial_state[:, None].to(chunk_states.dtype), chunk_states], dim=1)
    boundary_decay = torch.exp(segsum(F.pad(a_cum[..., -1], (1, 0))))  # b h (c+1) (c+1)
    states = torch.einsum("bhzc,bchpn->bzhpn", boundary_decay, chunk_states)
    entering, final_state = states[:, :-1], states[:, -1]

    # 4. Output of the entering state, decayed to each position.
    y_off = torch.einsum("bclhn,bchpn,bhcl->bclhp", C, entering, torch.exp(a_cum))
    y = (y_diag + y_off).reshape(batch, chunks * chunk_size, heads, head_dim)
    return y[:, :length], final_state


def ssd_final_state(x: Tensor, dt: Tensor, A: Tensor, B: Tensor, initial_state: Tensor | None = None) -> Tensor:
    """The state after the last step alone, S_T = Σ_t exp(Σ_{s>t} dt_s A) dt_t x_t ⊗ B_t (+ decayed S_0).

    O(length) and without the chunk matrices: what a classifier reading the last step needs.
    """
    heads = x.shape[2]
    B = _per_head(B, heads)  # b l h n
    log_decay = (dt * A).cumsum(dim=1)  # b l h
    to_end = torch.exp(log_decay[:, -1:] - log_decay)  # b l h, in (0, 1]
    state = torch.einsum("blh,blhp,blhn->bhpn", to_end * dt, x, B)
    if initial_state is not None:
        state = state + torch.exp(log_decay[:, -1])[..., None, None] * initial_state
    return state


def ssd_step(state: Tensor, x_t: Tensor, dt_t: Tensor, A: Tensor, B_t: Tensor, C_t: Tensor) -> tuple[Tensor, Tensor]:
    """One recurrence step → (y_t (batch, heads, head_dim), new_state (batch, heads, head_dim, state_dim)).

    x_t (batch, heads, head_dim), dt_t (batch, heads), B_t and C_t (batch, groups, state_dim).
    """
    heads = x_t.shape[1]
    B_t, C_t = _per_head(B_t, heads), _per_head(C_t, heads)
    decay = torch.exp(dt_t * A)[..., None, None]
    new_state = decay * state + (dt_t[..., None] * x_t)[..., None] * B_t[:, :, None, :]
    return torch.einsum("bhpn,bhn->bhp", new_state, C_t), new_state


def ssd_reference(
    x: Tensor, dt: Tensor, A: Tensor, B: Tensor, C: Tensor, initial_state: Tensor | None = None
) -> tuple[Tensor, Tensor]:
    """Naive sequential loop over time, written out element-wise; the ground truth for the tests."""
    _check(x, dt, A, B, C)
    batch, length, heads, head_dim = x.shape
    groups, state_dim = B.shape[2:]
    per_group = heads // groups
    state = x.new_zeros(batch, heads, head_dim, state_dim) if initial_state is None else initial_state.clone()
    ys = []
    for t in range(length):
        y_t = x.new_empty(batch, heads, head_dim)
        for h in range(heads):
            g = h // per_group
            decay = torch.exp(dt[:, t, h] * A[h])[:, None, None]  # (batch, 1, 1)
            inject = (dt[:, t, h, None] * x[:, t, h])[:, :, None] * B[:, t, g, None, :]  # (batch, p, n)
            state[:, h] = decay * state[:, h] + inject
            y_t[:, h] = (state[:, h] * C[:, t, g, None, :]).sum(-1)
        ys.append(y_t)
    return torch.stack(ys, dim=1), state
