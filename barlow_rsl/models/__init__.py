"""Actor and critic models (rsl-rl 5.5.1 ``MLPModel``/``RNNModel`` subclasses), built by name from the algo YAMLs.

- :class:`BarlowActor`: BarlowWalk's GRU actor with history encoder and Barlow projector (``barlow``,
  ``ppo_no_barlow``); its critic is rsl-rl's own ``RNNModel``.
- :class:`HistoryMLPModel`: MLP over ``[policy, encoder(history)]`` (``mlp_history`` actor and critic).
- :class:`SLRActor`, :class:`SLRCritic`: the SLR baseline (``slr``).
"""

from .barlow_actor import BarlowActor
from .exportable import ExportableFeedForwardPolicy, ExportableRecurrentPolicy
from .history_mlp import HistoryMLPModel
from .slr import SLRActor, SLRCritic

__all__ = [
    "BarlowActor",
    "ExportableFeedForwardPolicy",
    "ExportableRecurrentPolicy",
    "HistoryMLPModel",
    "SLRActor",
    "SLRCritic",
]
