"""Building blocks of the BarlowWalk networks (plain PyTorch, built from rsl-rl's :class:`~rsl_rl.modules.MLP`)."""

from .distribution import SyncFreeGaussianDistribution
from .encoders import HistoryEncoder, build_mlp

__all__ = ["HistoryEncoder", "SyncFreeGaussianDistribution", "build_mlp"]
