"""K GRUs trained as one: a member-batched GRU (one `baddbmm` per time step) against K `nn.GRU` calls.

`torch.func.vmap` has no batching rule for `aten::gru`, so `surfclass bench train --members` cannot batch the
GRU's members. This times the obvious hand-written alternative: the input projections of all members in one
einsum, then per step one batched matmul of the hidden states. Forward and backward of a batch of 256 random
windows (32 inputs, hidden 64, the default GRU's sizes), one thread, CPU milliseconds (median of 5,
timed by `surfclass.bench.windows.measure`); the batched last hidden state is checked against the K GRUs first.

    python benchmarks/batched_gru.py [--members 1 4 8] [--lengths 8 80]
"""

from __future__ import annotations

import argparse
import statistics
from functools import partial

import torch
from torch import Tensor, nn

from surfclass.bench.windows import measure

BATCH, INPUTS, HIDDEN = 256, 32, 64


def batched_gru(x: Tensor, w_ih: Tensor, w_hh: Tensor, b_ih: Tensor, b_hh: Tensor) -> Tensor:
    """Last hidden states (K, batch, hidden) of K GRUs (PyTorch's gate equations) on inputs (K, batch, T, in)."""
    members, batch, length, _ = x.shape
    gates_in = (torch.einsum("kbti,kgi->tkbg", x, w_ih) + b_ih[None, :, None]).contiguous()
    h = x.new_zeros(members, batch, w_hh.shape[-1])
    w_hh_t = w_hh.transpose(1, 2)
    for t in range(length):
        r_i, z_i, n_i = gates_in[t].chunk(3, -1)
        r_h, z_h, n_h = torch.baddbmm(b_hh[:, None], h, w_hh_t).chunk(3, -1)
        r, z = torch.sigmoid(r_i + r_h), torch.sigmoid(z_i + z_h)
        n = torch.tanh(n_i + r * n_h)
        h = n + z * (h - n)
    return h


def separate_step(grus: list[nn.GRU], x: Tensor) -> None:
    sum(g(x[k])[1].sum() for k, g in enumerate(grus)).backward()


def batched_step(x: Tensor, weights: list[Tensor]) -> None:
    batched_gru(x, *weights).sum().backward()


def median_ms(step, *args, repeats: int = 5) -> float:
    """Median CPU milliseconds of `step(*args)` over `repeats` calls after a warm-up one."""
    times, _, _ = measure(partial(step, *args), repeats)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, nargs="+", default=[1, 4, 8])
    parser.add_argument("--lengths", type=int, nargs="+", default=[8, 80])
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    print("| L | K | K nn.GRU, ms | batched, ms | ratio (K nn.GRU / batched) |")
    print("|---|---|---|---|---|")
    for length in args.lengths:
        for members in args.members:
            grus = [nn.GRU(INPUTS, HIDDEN, batch_first=True) for _ in range(members)]
            weights = [
                nn.Parameter(torch.stack([getattr(g, name).detach() for g in grus]))
                for name in ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0")
            ]
            x = torch.randn(members, BATCH, length, INPUTS)
            reference = torch.stack([g(x[k])[1][0] for k, g in enumerate(grus)])
            torch.testing.assert_close(batched_gru(x, *weights), reference, rtol=1e-4, atol=1e-5)
            separate, batched = median_ms(separate_step, grus, x), median_ms(batched_step, x, weights)
            print(f"| {length} | {members} | {separate:.1f} | {batched:.1f} | {separate / batched:.2f} |", flush=True)


if __name__ == "__main__":
    main()
