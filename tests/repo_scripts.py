"""The repository's command-line scripts (train.py, play.py, scripts/*.py) as modules, to call in process."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

REPO = Path(__file__).resolve().parents[1]


def load_script(path: str) -> ModuleType:
    """The script at ``path`` (relative to the repository root, e.g. ``"play.py"``), executed as a fresh module
    named ``<stem>_script``."""
    spec = importlib.util.spec_from_file_location(f"{Path(path).stem}_script", REPO / path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
