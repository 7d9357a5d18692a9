"""Building blocks of the BarlowWalk networks (plain PyTorch, built from rsl-rl's :class:`~rsl_rl.modules.MLP`)."""

from .encoders import HistoryEncoder, build_mlp

__all__ = ["HistoryEncoder", "build_mlp"]
