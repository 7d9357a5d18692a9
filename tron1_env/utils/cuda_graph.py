"""A torch function replayed as one CUDA graph: hundreds of small kernels for the price of one launch."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import Any

import torch


class GraphedCall:
    """``fn()`` run eagerly for its first ``eager_calls`` calls, then captured once and replayed as a CUDA graph.

    The contract of a captured function (the usual one of CUDA graphs):
    - it reads and writes the same tensors at every call: state it reads that other code changes must be
      changed in place (``copy_``, ``add_``), never by assigning a new tensor to the attribute. Under
      ``torch.compile`` that includes ``self.x += y``: dynamo may bind ``self.x`` to a new tensor there (it did
      for ``LeggedRobot``'s ``feet_air_time``), so compiled code calls the in-place methods;
    - it has no host synchronisation, no data-dependent shapes and no Python branches on values that change;
      random draws come from the default generator or from one of ``generators`` (registered with the graph, so
      that every replay draws new numbers);
    - what it returns, and tensors it assigns to attributes, live in the graph's memory and are overwritten by
      the next replay: copy them to keep them. With an ``owner``, the attributes of ``owner`` that the capture
      bound to new tensors are bound to those again after every replay, so that eager code that rebinds them
      between replays (a reset outside the step) cannot leave them stale.

    Kernels that other libraries launch on side streams which wait for the capturing stream and are waited for
    again (Warp's, through ``Simulation._on_warp``) are captured with the torch kernels. The eager calls warm up
    lazily created state (cuBLAS workspaces, kernel modules) on the stream the graph is then captured on. Where
    capture is off, the device is not CUDA, or capture fails (a warning says why), every call runs ``fn``
    eagerly, with the same results. :meth:`reset` drops the graph after the structure of the state changed.

    Args:
        fn: The function, without arguments.
        device: Its device.
        enabled: Capture at all.
        eager_calls: Plain calls before the capture.
        owner: Object whose tensor attributes the graph keeps bound (see above).
        generators: Custom ``torch.Generator`` s that ``fn`` draws from.
    """

    def __init__(self, fn: Callable[[], Any], device: torch.device, enabled: bool = True, eager_calls: int = 2,
                 owner: object | None = None, generators: Sequence[torch.Generator] = ()) -> None:
        self.fn = fn
        self.enabled = enabled and device.type == "cuda"
        self.eager_calls = eager_calls
        self.owner = owner
        self.generators = tuple(generators)
        self.calls = 0
        self.graph: torch.cuda.CUDAGraph | None = None
        self.outputs: Any = None
        self.bindings: dict[str, torch.Tensor] = {}
        self.stream = torch.cuda.Stream(device) if self.enabled else None

    @property
    def captured(self) -> bool:
        return self.graph is not None

    def reset(self) -> None:
        """Forget the graph: the next call runs eagerly and the one after captures again."""
        self.graph, self.outputs, self.bindings = None, None, {}
        self.calls = self.eager_calls - 1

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
        if self.bindings:
            vars(self.owner).update(self.bindings)
        return self.outputs

    def _eager_on_own_stream(self) -> Any:
        self.stream.wait_stream(torch.cuda.current_stream())
        with torch.cuda.stream(self.stream):
            out = self.fn()
        torch.cuda.current_stream().wait_stream(self.stream)
        return out

    def _tensor_attributes(self) -> dict[str, torch.Tensor]:
        if self.owner is None:
            return {}
        return {name: value for name, value in vars(self.owner).items() if isinstance(value, torch.Tensor)}

    def _capture(self) -> None:
        graph = torch.cuda.CUDAGraph()
        before = self._tensor_attributes()
        try:
            for generator in self.generators:
                graph.register_generator_state(generator)
            self.stream.wait_stream(torch.cuda.current_stream())
            with torch.cuda.graph(graph, stream=self.stream):
                self.outputs = self.fn()
        except Exception as error:  # noqa: BLE001 - any capture failure falls back to eager calls
            warnings.warn(f"{getattr(self.fn, '__qualname__', self.fn)}: no CUDA graph ({error}); running it eagerly.")
            self.enabled, self.outputs = False, None
            return
        self.bindings = {name: value for name, value in self._tensor_attributes().items()
                         if before.get(name) is not value}
        self.graph = graph
