"""BarlowWalk learning: an extension of rsl-rl-lib 5.5.1 (pinned) with the paper's method and its baselines.

- :mod:`barlow_rsl.losses`: ``barlow_twins_loss``, ``cross_correlation``, ``slr_triplet_loss``
- :mod:`barlow_rsl.modules`: ``HistoryEncoder``, ``build_mlp``
- :mod:`barlow_rsl.models`: ``BarlowActor``, ``HistoryMLPModel``, ``SLRActor``, ``SLRCritic``
- :mod:`barlow_rsl.algorithms`: ``BarlowPPO``, ``SLRPPO`` (``AuxLossPPO``)
- :mod:`barlow_rsl.export`: ``export_policy``, ``read_metadata``, ``ExportedPolicy``
- :mod:`barlow_rsl.config`: the algo YAMLs of ``configs/algos/`` (``load_algo_config``, ``apply_overrides``)

Submodules are imported on use, so ``import barlow_rsl`` stays light.
"""

ALGOS = ("barlow", "ppo_no_barlow", "mlp_history", "slr")
"""Names of the algorithm configs in ``configs/algos/``."""

__all__ = ["ALGOS"]
