"""One device spelling for torch and Warp."""

from __future__ import annotations

import torch

from tron1_env.utils.config import ConfigError


def resolve_device(device: str | torch.device) -> torch.device:
    """The torch device ``device`` names, with an explicit index on CUDA.

    Accepts what a torch user passes: ``"cpu"``, ``"cuda"``, ``"cuda:1"``, ``torch.device("cuda")``. Warp's device
    lookup needs an index, so a bare ``cuda`` becomes the current CUDA device (``cuda:0`` unless changed).

    Raises:
        ConfigError: an unknown device type, or a CUDA device that this machine does not have.
    """
    try:
        device = torch.device(device)
    except (RuntimeError, TypeError) as error:
        raise ConfigError(f"Unknown device '{device}': use 'cpu', 'cuda' or 'cuda:<index>'.") from error
    if device.type == "cpu":
        return torch.device("cpu")
    if device.type != "cuda":
        raise ConfigError(f"Unsupported device '{device}': use 'cpu', 'cuda' or 'cuda:<index>'.")
    count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if count == 0:
        raise ConfigError(f"Device '{device}' asked for, but this machine has no CUDA GPU: use --device cpu.")
    index = torch.cuda.current_device() if device.index is None else device.index
    if index >= count:
        valid = ", ".join(f"cuda:{i}" for i in range(count))
        raise ConfigError(f"Device '{device}' does not exist: this machine has {valid}.")
    return torch.device("cuda", index)
