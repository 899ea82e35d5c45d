"""Resumable training state: tensors in safetensors, everything else in JSON (never pickle).

`checkpoint.json` names the tensor file of its epoch; it is replaced only after that file is
complete, so a run killed at any moment resumes from its last completed epoch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file

from surfclass.io import read_json, save_tensors_atomic, write_json_atomic

STATE_FILE = "checkpoint.json"


def save_checkpoint(run_dir: Path, epoch: int, tensors: dict[str, torch.Tensor], state: dict[str, Any]) -> None:
    """Write the tensors of `epoch`, then point checkpoint.json at them; drop older tensor files."""
    name = f"checkpoint-e{epoch:04d}.safetensors"
    save_tensors_atomic(run_dir / name, tensors)
    write_json_atomic(run_dir / STATE_FILE, {**state, "epoch": epoch, "tensors": name})
    for old in run_dir.glob("checkpoint-e*.safetensors"):
        if old.name != name:
            old.unlink()


def load_checkpoint(run_dir: Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]] | None:
    """The last completed epoch's tensors and state, or None when the run has no checkpoint."""
    path = run_dir / STATE_FILE
    if not path.is_file():
        return None
    state = read_json(path)
    return load_file(str(run_dir / state["tensors"])), state


def clear_checkpoint(run_dir: Path) -> None:
    for path in [*run_dir.glob("checkpoint-e*.safetensors"), run_dir / STATE_FILE]:
        path.unlink(missing_ok=True)


def prefixed(prefix: str, tensors: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {f"{prefix}.{k}": v for k, v in tensors.items()}


def unprefixed(prefix: str, tensors: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    start = len(prefix) + 1
    return {k[start:]: v for k, v in tensors.items() if k.startswith(prefix + ".")}


def optimizer_to_state(optimizer: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Split an optimizer's state dict into tensors (for safetensors) and plain JSON data."""
    raw = optimizer.state_dict()
    tensors, scalars = {}, {}
    for index, entry in raw["state"].items():
        for key, value in entry.items():
            if torch.is_tensor(value):
                tensors[f"{index}.{key}"] = value
            else:
                scalars[f"{index}.{key}"] = value
    return tensors, {"param_groups": raw["param_groups"], "scalars": scalars}


def optimizer_from_state(
    optimizer: torch.optim.Optimizer, tensors: dict[str, torch.Tensor], data: dict[str, Any]
) -> None:
    state: dict[int, dict[str, Any]] = {}
    for flat, value in [*tensors.items(), *data["scalars"].items()]:
        index, key = flat.split(".", 1)
        state.setdefault(int(index), {})[key] = value
    optimizer.load_state_dict({"state": state, "param_groups": data["param_groups"]})
