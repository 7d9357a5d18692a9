"""Offscreen rendering in tests: MuJoCo reads ``MUJOCO_GL`` when it is first imported, so choose it here, before
any test module imports MuJoCo (as ``play.py --video`` does before its imports)."""

import os

from barlowwalk.video import offscreen_backend

if "MUJOCO_GL" not in os.environ and offscreen_backend() is not None:
    os.environ["MUJOCO_GL"] = offscreen_backend()
