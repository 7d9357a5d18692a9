"""scripts/cuda_kernel_cache.py: a CPU machine builds the CUDA binaries that a GPU machine would build.

On the dev box (2026-12-16) the tool's cache for both tasks held every one of the 54 binaries that an H200 had
compiled, byte for byte; these tests check the two things that made that work: the block size a CUDA launch would
use is recorded (a module's hash depends on it, and Warp forces it to 1 on the CPU), and the binary lands under the
name the GPU looks for. Warp's wheel carries NVRTC, so this runs without a GPU.
"""

import tarfile

import pytest
import warp as wp
from warp._src import context as warp_context

from repo_scripts import load_script


@wp.kernel(module="unique")
def scale(x: wp.array(dtype=float), factor: float):
    i = wp.tid()
    x[i] = x[i] * factor


@wp.kernel(module="unique")
def scale_rows(x: wp.array2d(dtype=float), factor: float):
    i, lane = wp.tid()
    if lane == 0:
        for j in range(x.shape[1]):
            x[i, j] = x[i, j] * factor


@pytest.fixture
def tool(monkeypatch):
    """The tool, with Warp's launch functions restored after the test (``record_launches`` replaces them)."""
    for name in ("launch", "launch_tiled", "get_suggested_block_size"):
        monkeypatch.setattr(warp_context, name, getattr(warp_context, name))
        monkeypatch.setattr(wp, name, getattr(wp, name))
    return load_script("scripts/cuda_kernel_cache.py")


def test_records_the_block_size_of_a_cuda_launch(tool):
    launched = tool.record_launches()
    x, rows = wp.ones(4, dtype=float, device="cpu"), wp.ones((2, 3), dtype=float, device="cpu")
    wp.launch(scale, dim=4, inputs=[x, 2.0], device="cpu")
    wp.launch(scale, dim=4, inputs=[x, 2.0], device="cpu", block_dim=64)
    wp.launch_tiled(scale_rows, dim=[2], inputs=[rows, 2.0], device="cpu", block_dim=32)
    assert x.numpy().tolist() == [4.0] * 4 and rows.numpy().tolist() == [[2.0] * 3] * 2  # the launches ran
    assert launched == {(scale.module, tool.CUDA_DEFAULT_BLOCK_DIM), (scale.module, 64), (scale_rows.module, 32)}


def test_compiles_the_binary_the_gpu_looks_for(tool, tmp_path, monkeypatch):
    monkeypatch.setattr(wp.config, "kernel_cache_dir", str(tmp_path))
    assert tool.compile_for_cuda({(scale.module, 64)}, arch=90) == []
    name = scale.module.get_module_identifier(block_dim=64)
    assert name != scale.module.get_module_identifier(block_dim=1)  # the CPU variant is another module
    cubin = tmp_path / name / f"{name}.sm90.cubin"
    assert cubin.stat().st_size > 0 and (tmp_path / name / f"{name}.meta").exists()
    assert cubin.read_bytes()[:4] == b"\x7fELF"
    assert tool.archive({(scale.module, 64)}, 90, str(tmp_path / "cache.tgz")) == 1
    with tarfile.open(tmp_path / "cache.tgz") as tar:  # unpacked into /tmp, it is WARP_CACHE_PATH=/tmp/warpcache
        assert sorted(tar.getnames()) == [f"warpcache/{tmp_path.name}/{name}/{name}.meta",
                                          f"warpcache/{tmp_path.name}/{name}/{name}.sm90.cubin"]
