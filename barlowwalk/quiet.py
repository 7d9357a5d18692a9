"""Silence the library warnings that every ``play.py`` run printed and that say nothing about the user's run.

Each filter names one known message (not a blanket ignore); anything else still shows. They come from exporting
the policy: ``torch.onnx.export`` (its dynamo path traces with ``torch.export``) and TorchScript (``policy.pt``).
"""

from __future__ import annotations

import logging
import warnings

KNOWN_WARNINGS = (
    # torch.export internals, once per traced graph
    (FutureWarning, r"_check_is_size will be removed"),
    (FutureWarning, r"`isinstance\(treespec, LeafSpec\)` is deprecated"),
    # the GRU's flat weight list is rebuilt while tracing; the exported graph is checked against torch anyway
    (UserWarning, r"The tensor attributes .* were assigned during export"),
    # the policy's inputs share one batch axis, which the exporter names once
    (UserWarning, r"# The axis name: \w+ will not be used"),
    # TorchScript is deprecated upstream; policy.pt stays TorchScript for deploy code that loads it with torch.jit
    (DeprecationWarning, r"`torch\.jit\.\w+` is deprecated"),
    (FutureWarning, r"`torch\.jit\.\w+` is deprecated"),
)
QUIET_LOGGERS = (
    # "torchvision is not installed. Skipping torchvision::nms" (4 lines): the policy has no torchvision ops
    "torch.onnx._internal.exporter._registration",
)


def silence_known_warnings() -> None:
    """Install the filters of :data:`KNOWN_WARNINGS` and quiet :data:`QUIET_LOGGERS` (errors still show), and
    Warp's start-up banner. Call it before the first export, after torch is imported."""
    for category, message in KNOWN_WARNINGS:
        warnings.filterwarnings("ignore", message=message, category=category)
    for name in QUIET_LOGGERS:
        logging.getLogger(name).setLevel(logging.ERROR)
    import warp

    warp.config.quiet = True  # the device and kernel-cache banner (printed again by every run)
