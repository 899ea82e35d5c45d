"""`mamba`: expanding MLP encoder → one pre-norm residual Mamba2 block → MLP on the last step → head.

The Mamba2 block (Dao & Gu 2024) follows the reference layout: in_proj to (z, x, B, C, dt);
depthwise causal conv (kernel d_conv) over x‖B‖C then SiLU; dt = softplus(dt + dt_bias);
A = -exp(A_log); the SSD scan; skip D·x; gated RMSNorm, norm(y·silu(z)); out_proj.
On CUDA, if `mamba_ssm` imports, its fused `mamba_chunk_scan_combined` replaces the pure-PyTorch
scan (same maths); it is never required and CPU always uses `ssd_chunked`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from surfclass.errors import ConfigError
from surfclass.models import register_model
from surfclass.models.funnel import FunnelMLP, funnel_dims
from surfclass.models.space import CategoricalParam, FloatParam, IntParam, check_int
from surfclass.models.ssd import ssd_chunked, ssd_final_state, ssd_step

EXPAND = 2
D_CONV = 4
DEFAULT_PARAMS = {
    "enc_layers": 2,
    "enc_dim": 24,
    "enc_factor": 2.0,
    "d_state": 16,
    "head_dim": 16,
    "ngroups": 1,
    "cls_layers": 1,
    "cls_factor": 0.5,
    "chunk_size": 32,
    "dropout": 0.0,
}
SEARCH_SPACE = {
    "enc_layers": IntParam(1, 3),
    "enc_dim": IntParam(8, 64, log=True),  # d_model up to 256: it sizes every matrix after the encoder
    "enc_factor": FloatParam(1.0, 2.0),
    "d_state": IntParam(8, 64, log=True),
    "head_dim": CategoricalParam((8, 16, 32)),
    "cls_layers": IntParam(1, 3),
    "cls_factor": FloatParam(0.3, 1.0),
}
_ENC = ("enc_dim", "enc_factor", "enc_layers")
_CLS = ("cls_factor", "cls_factor", "cls_layers")


@functools.cache
def _fused_scan() -> Callable | None:
    """mamba_ssm's fused chunked scan, or None when it is not installed or does not load."""
    try:
        from mamba_ssm.ops.triton.ssd_combined import mamba_chunk_scan_combined
    except Exception:  # ImportError, or a broken CUDA/triton install: fall back to PyTorch
        return None
    return mamba_chunk_scan_combined


class GatedRMSNorm(nn.Module):
    """RMSNorm of y·silu(z) with a learned scale (Mamba2's norm_before_gate=False)."""

    def __init__(self, dim: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(dim))

    def forward(self, y: Tensor, z: Tensor) -> Tensor:
        """Normalise y·silu(z) over the last axis."""
        y = y * F.silu(z)
        return y * torch.rsqrt(y.pow(2).mean(-1, keepdim=True) + self.eps) * self.weight


@dataclass
class Mamba2Cache:
    """Streaming state: the last d_conv conv inputs (batch, conv_dim, d_conv) and the SSM state."""

    conv: Tensor
    ssm: Tensor  # (batch, heads, head_dim, d_state)


class Mamba2Block(nn.Module):
    """Mamba2 mixer over (batch, length, d_model), with `step` for one-step-at-a-time streaming."""

    def __init__(
        self,
        d_model: int,
        d_state: int = 16,
        head_dim: int = 16,
        expand: int = EXPAND,
        ngroups: int = 1,
        d_conv: int = D_CONV,
        chunk_size: int = 32,
        use_kernel: bool = True,
    ) -> None:
        super().__init__()
        for name, value in (("d_model", d_model), ("d_state", d_state), ("head_dim", head_dim), ("expand", expand)):
            check_int(name, value, 1)
        for name, value in (("ngroups", ngroups), ("d_conv", d_conv), ("chunk_size", chunk_size)):
            check_int(name, value, 1)
        d_inner = expand * d_model
        if d_inner % head_dim:
            raise ConfigError(
                f"mamba: d_model * expand = {d_model} * {expand} = {d_inner} must be divisible by head_dim={head_dim}"
            )
        heads = d_inner // head_dim
        if heads % ngroups:
            raise ConfigError(f"mamba: the number of heads ({heads}) must be divisible by ngroups={ngroups}")
        self.d_inner, self.d_state, self.head_dim, self.heads, self.ngroups = d_inner, d_state, head_dim, heads, ngroups
        self.chunk_size, self.use_kernel = chunk_size, use_kernel
        self.conv_dim = d_inner + 2 * ngroups * d_state
        self.in_proj = nn.Linear(d_model, d_inner + self.conv_dim + heads, bias=False)
        self.conv1d = nn.Conv1d(self.conv_dim, self.conv_dim, d_conv, groups=self.conv_dim, padding=d_conv - 1)
        # dt initialised log-uniform in [1e-3, 1e-1]; dt_bias is its inverse softplus.
        dt = torch.exp(torch.rand(heads) * (math.log(0.1) - math.log(1e-3)) + math.log(1e-3)).clamp(min=1e-4)
        self.dt_bias = nn.Parameter(dt + torch.log(-torch.expm1(-dt)))
        self.A_log = nn.Parameter(torch.log(torch.empty(heads).uniform_(1, 16)))
        self.D = nn.Parameter(torch.ones(heads))
        self.norm = GatedRMSNorm(d_inner)
        self.out_proj = nn.Linear(d_inner, d_model, bias=False)

    def _split(self, zxbcdt: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        return zxbcdt.split([self.d_inner, self.conv_dim, self.heads], dim=-1)

    def _scan(self, x: Tensor, dt: Tensor, A: Tensor, B: Tensor, C: Tensor) -> Tensor:
        fused = _fused_scan() if self.use_kernel and x.is_cuda and x.dtype != torch.float64 else None
        if fused is not None:
            return fused(x.contiguous(), dt.contiguous(), A, B.contiguous(), C.contiguous(), self.chunk_size)
        return ssd_chunked(x, dt, A, B, C, self.chunk_size)[0]

    def _inputs(self, u: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
        """z, x (b l h p), dt (b l h), B and C (b l g n) of a sequence."""
        batch, length, _ = u.shape
        z, xBC, dt = self._split(self.in_proj(u))
        xBC = F.silu(self.conv1d(xBC.transpose(1, 2))[..., :length].transpose(1, 2))
        x, B, C = xBC.split([self.d_inner, self.ngroups * self.d_state, self.ngroups * self.d_state], dim=-1)
        x = x.reshape(batch, length, self.heads, self.head_dim)
        B = B.reshape(batch, length, self.ngroups, self.d_state)
        C = C.reshape(batch, length, self.ngroups, self.d_state)
        return z, x, F.softplus(dt + self.dt_bias), B, C

    def forward(self, u: Tensor) -> Tensor:
        """(batch, length, d_model) → (batch, length, d_model), causal in time."""
        batch, length, _ = u.shape
        z, x, dt, B, C = self._inputs(u)
        y = self._scan(x, dt, -torch.exp(self.A_log), B, C) + self.D[:, None] * x
        return self.out_proj(self.norm(y.reshape(batch, length, self.d_inner), z))

    def forward_last(self, u: Tensor) -> Tensor:
        """The output at the last time step only, (batch, d_model): equal to forward(u)[:, -1], in O(length)."""
        batch = u.shape[0]
        z, x, dt, B, C = self._inputs(u)
        state = ssd_final_state(x, dt, -torch.exp(self.A_log), B)
        heads = self.heads
        C_last = C[:, -1].repeat_interleave(heads // self.ngroups, dim=1)  # b h n
        y = torch.einsum("bhpn,bhn->bhp", state, C_last) + self.D[:, None] * x[:, -1]
        return self.out_proj(self.norm(y.reshape(batch, self.d_inner), z[:, -1]))

    def allocate_cache(
        self, batch: int, dtype: torch.dtype | None = None, device: torch.device | None = None
    ) -> Mamba2Cache:
        """Zero streaming state for `batch` sequences (parameter dtype/device unless given)."""
        dtype = dtype or self.D.dtype
        device = device or self.D.device
        conv = torch.zeros(batch, self.conv_dim, self.conv1d.kernel_size[0], dtype=dtype, device=device)
        ssm = torch.zeros(batch, self.heads, self.head_dim, self.d_state, dtype=dtype, device=device)
        return Mamba2Cache(conv, ssm)

    def step(self, inputs_t: Tensor, cache: Mamba2Cache) -> tuple[Tensor, Mamba2Cache]:
        """One time step: (batch, d_model) and the cache → (output (batch, d_model), updated cache)."""
        batch = inputs_t.shape[0]
        z, xBC, dt = self._split(self.in_proj(inputs_t))
        conv = torch.cat([cache.conv[..., 1:], xBC[..., None]], dim=-1)
        xBC = F.silu((conv * self.conv1d.weight[:, 0]).sum(-1) + self.conv1d.bias)
        x, B, C = xBC.split([self.d_inner, self.ngroups * self.d_state, self.ngroups * self.d_state], dim=-1)
        x = x.reshape(batch, self.heads, self.head_dim)
        dt = F.softplus(dt + self.dt_bias)
        B, C = B.reshape(batch, self.ngroups, self.d_state), C.reshape(batch, self.ngroups, self.d_state)
        y, ssm = ssd_step(cache.ssm, x, dt, -torch.exp(self.A_log), B, C)
        y = (y + self.D[:, None] * x).reshape(batch, self.d_inner)
        return self.out_proj(self.norm(y, z)), Mamba2Cache(conv, ssm)


@register_model("mamba")
class MambaClassifier(nn.Module):
    """Mamba2 classifier reading the last time step.

    The last encoder width (the block's d_model) is rounded up to a multiple of
    head_dim / gcd(head_dim, expand), so that d_model * expand splits into whole heads for any
    sampled configuration.
    """

    def __init__(
        self,
        input_dim: int,
        num_classes: int,
        seq_len: int,
        enc_layers: int = 2,
        enc_dim: int = 24,
        enc_factor: float = 2.0,
        d_state: int = 16,
        head_dim: int = 16,
        ngroups: int = 1,
        cls_layers: int = 1,
        cls_factor: float = 0.5,
        chunk_size: int = 32,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        check_int("enc_layers", enc_layers, 1)
        check_int("head_dim", head_dim, 1)
        dims = funnel_dims(enc_dim, enc_factor, enc_layers, _ENC)
        multiple = head_dim // math.gcd(head_dim, EXPAND)
        dims[-1] = -(-dims[-1] // multiple) * multiple
        self.encoder = FunnelMLP(input_dim, dims, dropout=dropout)
        d_model = self.encoder.out_dim
        self.norm = nn.LayerNorm(d_model)
        self.block = Mamba2Block(d_model, d_state, head_dim, EXPAND, ngroups, D_CONV, chunk_size)
        self.norm_f = nn.LayerNorm(d_model)
        cls_dims = funnel_dims(d_model * cls_factor, cls_factor, cls_layers, _CLS)
        self.classifier = FunnelMLP(d_model, cls_dims, dropout=dropout)
        self.head = nn.Linear(self.classifier.out_dim, num_classes)

    def embed(self, x: Tensor) -> Tensor:
        """(batch, length, input_dim) → the penultimate activations (batch, head input) of the last step."""
        h = self.encoder(x)
        last = h[:, -1] + self.block.forward_last(self.norm(h))
        return self.classifier(self.norm_f(last))

    def forward(self, x: Tensor) -> Tensor:
        """(batch, length, input_dim) → logits (batch, num_classes)."""
        return self.head(self.embed(x))
