"""A torch function replayed as one CUDA graph: hundreds of small kernels for the price of one launch."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import torch


class GraphedCall:
    """``fn()`` run eagerly for its first ``eager_calls`` calls, then captured once and replayed as a CUDA graph.

    The contract of a captured function (the usual one of CUDA graphs):
    - it reads and writes the same tensors at every call: state it reads that other code changes must be
      changed in place (``copy_``, ``+=``), never by assigning a new tensor to the attribute;
    - it has no host synchronisation, no data-dependent shapes and no random draws (a replay would not advance a
      custom ``torch.Generator``);
    - what it returns, and tensors it assigns to attributes, live in the graph's memory and are overwritten by
      the next replay: copy them to keep them.

    The eager calls warm up lazily created state (cuBLAS workspaces, caches) on the stream the graph is then
    captured on. Where capture is off, the device is not CUDA, or capture fails (a warning says why), every call
    runs ``fn`` eagerly, with the same results.

    Args:
        fn: The function, without arguments.
        device: Its device.
        enabled: Capture at all.
        eager_calls: Plain calls before the capture.
    """

    def __init__(self, fn: Callable[[], Any], device: torch.device, enabled: bool = True, eager_calls: int = 2) -> None:
        self.fn = fn
        self.enabled = enabled and device.type == "cuda"
        self.eager_calls = eager_calls
        self.calls = 0
        self.graph: torch.cuda.CUDAGraph | None = None
        self.outputs: Any = None
        self.stream = torch.cuda.Stream(device) if self.enabled else None

    @property
    def captured(self) -> bool:
        return self.graph is not None

    def __call__(self) -> Any:
        if not self.enabled:
            return self.fn()
        self.calls += 1
        if self.graph is None and self.calls <= self.eager_calls:
            return self._eager_on_own_stream()
        if self.graph is None:
            self._capture()
            if self.graph is None:
                return self.fn()
        self.graph.replay()
        return self.outputs

    def _eager_on_own_stream(self) -> Any:
        self.stream.wait_stream(torch.cuda.current_stream())
        with torch.cuda.stream(self.stream):
            out = self.fn()
        torch.cuda.current_stream().wait_stream(self.stream)
        return out

    def _capture(self) -> None:
        graph = torch.cuda.CUDAGraph()
        try:
            self.stream.wait_stream(torch.cuda.current_stream())
            with torch.cuda.graph(graph, stream=self.stream):
                self.outputs = self.fn()
        except Exception as error:  # noqa: BLE001 - any capture failure falls back to eager calls
            warnings.warn(f"{getattr(self.fn, '__qualname__', self.fn)}: no CUDA graph ({error}); running it eagerly.")
            self.enabled, self.outputs = False, None
            return
        self.graph = graph
