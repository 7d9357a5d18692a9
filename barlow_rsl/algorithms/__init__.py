"""Learning algorithms: rsl-rl 5.5.1 ``PPO`` subclasses with an auxiliary loss in the same backward pass."""

from .aux_loss import AuxLossPPO, AuxLossSlot
from .barlow_ppo import BarlowPPO
from .slr_ppo import SLRPPO

__all__ = ["AuxLossPPO", "AuxLossSlot", "BarlowPPO", "SLRPPO"]
