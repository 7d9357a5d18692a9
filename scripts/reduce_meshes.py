"""Reduce LimX's TRON1 leg meshes to the small visual meshes in ``resources/robots/tron1/meshes/``.

    pip install -e '.[dev]'   # fast-simplification, a dev-only tool
    python scripts/reduce_meshes.py ../shared/reference/tron1/meshes --faces 1200

Reads each binary STL (metres, in its link's frame), merges the duplicated corners of its triangles, decimates it by
quadric edge collapse to about ``--faces`` triangles, and writes a binary STL of the same name. Only the output is
committed; the meshes are visual only (see ``resources/robots/tron1/tron1.xml``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

OUT_DIR = Path(__file__).resolve().parents[1] / "resources" / "robots" / "tron1" / "meshes"
STL_TRIANGLE = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attr", "<u2")])


def read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices [V, 3] float32, faces [F, 3] int64)`` of a binary STL, shared corners merged."""
    raw = path.read_bytes()
    count = int(np.frombuffer(raw, "<u4", 1, 80)[0])
    triangles = np.frombuffer(raw, STL_TRIANGLE, count, 84)
    vertices, faces = np.unique(triangles["corners"].reshape(-1, 3), axis=0, return_inverse=True)
    return vertices, faces.reshape(-1, 3)


def write_stl(path: Path, vertices: np.ndarray, faces: np.ndarray, header: bytes) -> None:
    """A binary STL of ``faces`` [F, 3] into ``vertices`` [V, 3], with unit face normals."""
    corners = vertices[faces].astype(np.float32)
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    triangles = np.zeros(len(faces), STL_TRIANGLE)
    triangles["normal"], triangles["corners"] = normals, corners
    path.write_bytes(header.ljust(80, b" ")[:80] + np.uint32(len(faces)).tobytes() + triangles.tobytes())


def main() -> None:
    import fast_simplification

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("source", type=Path, help="folder of LimX's *_Link.STL meshes")
    parser.add_argument("--faces", type=int, default=1200, help="target triangles per mesh")
    parser.add_argument("--out", type=Path, default=OUT_DIR)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for path in sorted(args.source.glob("*_Link.STL")):
        vertices, faces = read_stl(path)
        reduction = max(0.0, 1.0 - args.faces / len(faces))
        small_v, small_f = fast_simplification.simplify(vertices, faces, target_reduction=reduction)
        out = args.out / path.name
        write_stl(out, small_v, small_f, b"LimX Dynamics TRON1 (Apache-2.0), decimated for BarlowWalk")
        print(f"{path.name}: {len(faces)} -> {len(small_f)} triangles, {out.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
