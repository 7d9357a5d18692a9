"""Export a trained actor (encoders and normalizers included) to TorchScript and ONNX, and run the exported files.

``export_policy(actor, out_dir, metadata)`` writes ``policy.pt`` (TorchScript), ``policy.onnx`` (opset 18) and
``policy.json`` (the same metadata, for humans and tools) and returns ``(jit_path, onnx_path)``. It works for every
actor of this package (:class:`~barlow_rsl.models.BarlowActor`, :class:`~barlow_rsl.models.HistoryMLPModel`,
:class:`~barlow_rsl.models.SLRActor`). Both files hold the same stateless graph, batch size free:

================  =====================  ==============================================================
name              shape                  meaning
================  =====================  ==============================================================
``policy``        ``[B, 35]`` float32    raw ``policy`` observation group (normalization is inside)
``history``       ``[B, H]`` float32     raw window: ``history`` (H = 175) or ``slr_history`` (H = 350)
``h_in``          ``[1, B, 64]``         recurrent actors only: GRU state, zeros at an episode start
``actions``       ``[B, 8]``             deterministic action (distribution mean), before env scaling
``h_out``         ``[1, B, 64]``         recurrent actors only: feed back as the next ``h_in``
================  =====================  ==============================================================

Metadata: the caller's dict (joint order, default pose, gains, scales, ...) plus ``"io"`` (the table above for this
actor: ``{"inputs": [...], "outputs": [...]}``, one ``{"name", "shape", "dtype"[, "obs_groups"]}`` entry per tensor,
in the graph's positional order) and ``"recurrent"`` (bool). Key order is kept as given. In ONNX every top-level key
is a ``metadata_props`` entry whose value is JSON; in TorchScript the whole dict is the extra file ``metadata.json``.

Running the files without this package::

    # ONNX Runtime
    sess = onnxruntime.InferenceSession("policy.onnx")
    meta = {p.key: json.loads(p.value) for p in onnx.load("policy.onnx").metadata_props}
    h = np.zeros([1, 1, 64], np.float32)
    actions, h = sess.run(["actions", "h_out"], {"policy": obs, "history": hist, "h_in": h})

    # TorchScript
    extra = {"metadata.json": ""}
    net = torch.jit.load("policy.pt", _extra_files=extra)
    actions, h = net(obs, hist, h)

or with :class:`ExportedPolicy`, which keeps the hidden state:
``ExportedPolicy("policy.onnx")(policy=..., history=...)``.
"""

from __future__ import annotations

import json
import numpy as np
import os
import torch
import torch.nn as nn

__all__ = ["ExportedPolicy", "export_policy", "io_entries", "read_metadata"]

METADATA_FILE = "metadata.json"


def _jsonable(value):
    """Convert tensors/arrays inside the metadata to lists."""
    if isinstance(value, (torch.Tensor, np.ndarray)):
        return value.tolist()
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _io_entry(name: str, spec: dict) -> dict:
    """One tensor of the graph's signature: name first, then shape (``-1``: batch), dtype, observation groups."""
    return {"name": name, "shape": spec["shape"], "dtype": "float32", **{k: v for k, v in spec.items() if k != "shape"}}


def io_entries(metadata: dict, kind: str = "inputs") -> dict[str, dict]:
    """``{name: entry}`` of the metadata's graph inputs (or ``"outputs"``), in the graph's order."""
    return {entry["name"]: entry for entry in metadata["io"][kind]}


def export_policy(
    actor: nn.Module,
    out_dir: str | os.PathLike,
    metadata: dict | None = None,
    filename: str = "policy",
    opset_version: int = 18,
) -> tuple[str, str]:
    """Export ``actor`` to ``<out_dir>/<filename>.pt`` (TorchScript) and ``<out_dir>/<filename>.onnx``.

    Args:
        actor: A model of :mod:`barlow_rsl.models` (its ``as_jit()`` gives the stateless export graph).
        out_dir: Output folder (created if needed).
        metadata: JSON-serializable dict to embed (joint order, default pose, gains, scales, ...). The keys ``io`` and
            ``recurrent`` are reserved.
        filename: Stem of the output files.
        opset_version: ONNX opset.

    Returns:
        ``(jit_path, onnx_path)``.
    """
    metadata = _jsonable(dict(metadata or {}))
    if {"io", "recurrent"} & set(metadata):
        raise ValueError("The metadata keys 'io' and 'recurrent' are reserved.")
    graph = actor.as_jit().cpu().eval()  # as_jit() copies the modules it needs
    if not hasattr(graph, "io_spec"):
        raise TypeError(f"{type(actor).__name__} has no barlow_rsl export graph (as_jit() must return one).")
    spec = graph.io_spec()
    io = {
        "inputs": [_io_entry(name, spec["inputs"][name]) for name in graph.input_names],
        "outputs": [_io_entry(name, spec["outputs"][name]) for name in graph.output_names],
    }
    full_metadata = {**metadata, "io": io, "recurrent": spec["recurrent"]}
    meta_json = json.dumps(full_metadata)

    os.makedirs(out_dir, exist_ok=True)
    jit_path = os.path.join(out_dir, f"{filename}.pt")
    onnx_path = os.path.join(out_dir, f"{filename}.onnx")
    with open(os.path.join(out_dir, f"{filename}.json"), "w", encoding="utf-8") as f:
        json.dump(full_metadata, f, indent=2)
        f.write("\n")

    # TorchScript
    torch.jit.save(torch.jit.script(graph), jit_path, _extra_files={METADATA_FILE: meta_json})

    # ONNX: traced at batch 2 (a batch of 1 would be specialized), batch dimension kept dynamic
    import onnx

    batch = torch.export.Dim("batch")
    dynamic_shapes = {name: {(1 if name == "h_in" else 0): batch} for name in graph.input_names}
    with torch.no_grad():
        program = torch.onnx.export(
            graph,
            graph.get_dummy_inputs(batch_size=2),
            input_names=graph.input_names,
            output_names=graph.output_names,
            opset_version=opset_version,
            dynamic_shapes=dynamic_shapes,
            dynamo=True,
            verbose=False,
        )
    model = program.model_proto
    for key, value in full_metadata.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, json.dumps(value)
    onnx.save(model, onnx_path)
    return jit_path, onnx_path


def read_metadata(path: str | os.PathLike) -> dict:
    """Metadata embedded in an exported ``.onnx`` or ``.pt`` file."""
    path = os.fspath(path)
    if path.endswith(".onnx"):
        import onnx

        model = onnx.load(path, load_external_data=False)
        return {p.key: json.loads(p.value) for p in model.metadata_props}
    extra = {METADATA_FILE: ""}
    torch.jit.load(path, map_location="cpu", _extra_files=extra)
    return json.loads(extra[METADATA_FILE])


class ExportedPolicy:
    """Run an exported ``.onnx`` (ONNX Runtime) or ``.pt`` (TorchScript) policy, keeping the GRU state.

    ``policy(policy=obs, history=window)`` returns the actions as a float32 numpy array ``[B, A]``; inputs are numpy
    arrays or tensors ``[B, ...]``. Call :meth:`reset` (all or some batch rows) at episode starts.
    """

    def __init__(self, path: str | os.PathLike, batch_size: int = 1) -> None:
        self.path = os.fspath(path)
        self.metadata = read_metadata(self.path)
        self.recurrent = bool(self.metadata["recurrent"])
        self.batch_size = batch_size
        if self.path.endswith(".onnx"):
            import onnxruntime

            self._session = onnxruntime.InferenceSession(self.path, providers=["CPUExecutionProvider"])
            self._jit = None
        else:
            self._session = None
            self._jit = torch.jit.load(self.path, map_location="cpu")
        self.h: np.ndarray | None = None
        self.reset()

    def reset(self, rows: np.ndarray | list[int] | None = None) -> None:
        """Zero the hidden state of all rows, or of ``rows`` only."""
        if not self.recurrent:
            return
        shape = list(io_entries(self.metadata)["h_in"]["shape"])
        shape[1] = self.batch_size
        if rows is None or self.h is None:
            self.h = np.zeros(shape, dtype=np.float32)
        else:
            self.h[:, rows] = 0.0

    def __call__(self, policy, history) -> np.ndarray:
        """One control step. Shapes: ``[B, P], [B, H] -> [B, A]``."""
        as_numpy = lambda x: x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else x  # noqa: E731
        inputs = [np.asarray(as_numpy(x), dtype=np.float32) for x in (policy, history)]
        if self.recurrent:
            inputs.append(self.h)  # type: ignore[arg-type]
        if self._session is not None:
            names = [i.name for i in self._session.get_inputs()]
            outputs = self._session.run(None, dict(zip(names, inputs)))
        else:
            with torch.no_grad():
                result = self._jit(*[torch.from_numpy(x) for x in inputs])  # type: ignore[misc]
            outputs = [r.numpy() for r in (result if isinstance(result, tuple) else (result,))]
        if self.recurrent:
            self.h = outputs[1]
        return outputs[0]
