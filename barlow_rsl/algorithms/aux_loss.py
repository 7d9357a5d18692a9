"""PPO with one extra loss term inside PPO's own backward pass, through the duck-typed ``symmetry`` slot.

rsl-rl 5.5.1's ``PPO.update()`` has no hook for an extra loss, but per mini-batch it does
(``rsl_rl/algorithms/ppo.py``)::

    if self.symmetry: self.symmetry.augment_batch(batch, original_batch_size)      # before the forward pass
    ...                                                                              # inside the autocast block
    if self.symmetry:
        symmetry_loss = self.symmetry.compute_loss(self.actor, batch, original_batch_size)
        if self.symmetry.use_mirror_loss:
            loss = loss + self.symmetry.mirror_loss_coeff * symmetry_loss
    ... loss.backward(); clip; optimizer.step() ...
    mean_symmetry_loss += symmetry_loss.item()                                       # -> loss_dict["symmetry"]

:class:`AuxLossPPO` puts an :class:`AuxLossSlot` in that slot, so the auxiliary loss joins the PPO loss before the
single ``backward()``/``optimizer.step()`` (one optimizer, end to end), with PPO's gradient clipping, mixed precision,
multi-GPU gradient reduction and KL-adaptive learning rate left untouched, and no line of ``update()`` copied. Real
symmetry augmentation is refused by rsl-rl for recurrent models anyway, and is refused here.

The price is a dependency on those five lines; the project pins ``rsl-rl-lib==5.5.1``, a version mismatch warns,
``update()`` raises if the slot was never called, and ``tests/test_barlow_algorithms.py`` checks that the auxiliary
gradient reaches the parameters only the auxiliary loss can train.
"""

from __future__ import annotations

import importlib.metadata
import torch
import warnings
from collections.abc import Callable
from tensordict import TensorDict

from rsl_rl.algorithms import PPO
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import unpad_trajectories

from barlow_rsl.algorithms.rollout_update import UPDATE_MODES, RolloutUpdate, UpdateMode, auto_update_mode
from barlow_rsl.storage import TrajectoryRolloutStorage

SUPPORTED_RSL_RL_VERSION = "5.5.1"


class AuxLossSlot:
    """Stand-in for :class:`rsl_rl.extensions.Symmetry` that only contributes a loss.

    ``compute_fn(batch) -> (loss, stats)`` is evaluated for every mini-batch; ``stats`` (scalar tensors) are summed on
    the device and averaged by :meth:`AuxLossPPO.update` (one host sync per update). With ``coef == 0`` the loss is
    computed without gradient, for logging only.
    """

    use_data_augmentation: bool = False

    def __init__(self, compute_fn: Callable[[RolloutStorage.Batch], tuple[torch.Tensor, dict]], coef: float) -> None:
        self.compute_fn = compute_fn
        self.mirror_loss_coeff = float(coef)
        self.use_mirror_loss = self.mirror_loss_coeff != 0.0
        self.num_calls = 0
        self.stat_sums: dict[str, torch.Tensor] = {}

    def __bool__(self) -> bool:
        """PPO tests the slot with ``if self.symmetry``."""
        return True

    def augment_batch(self, batch: RolloutStorage.Batch, original_batch_size: int) -> None:
        """No data augmentation."""
        return

    def compute_loss(
        self, actor: torch.nn.Module, batch: RolloutStorage.Batch, original_batch_size: int
    ) -> torch.Tensor:
        """Auxiliary loss of one mini-batch (a scalar tensor); accumulates its statistics."""
        with torch.set_grad_enabled(self.use_mirror_loss and torch.is_grad_enabled()):
            loss, stats = self.compute_fn(batch)
        for key, value in stats.items():
            value = value.detach().float()
            self.stat_sums[key] = self.stat_sums[key] + value if key in self.stat_sums else value
        self.num_calls += 1
        return loss

    def reset_stats(self) -> None:
        """Clear the accumulated statistics."""
        self.num_calls = 0
        self.stat_sums = {}


class AuxLossPPO(PPO):
    """rsl-rl PPO whose loss is ``PPO loss + aux_loss_coef * aux loss``, one optimizer.

    Subclasses set :attr:`aux_loss_name` (the key of the loss in ``update()``'s dict, logged as ``Loss/<name>``) and
    implement :meth:`compute_aux_loss`. The extra keyword arguments of ``__init__`` come from the ``algorithm`` section
    of the train config (``construct_algorithm`` passes them through).
    """

    aux_loss_name: str = "aux"

    def __init__(self, *args, aux_loss_coef: float = 1.0, update_mode: UpdateMode = "auto",
                 symmetry_cfg: dict | None = None, **kwargs) -> None:
        if update_mode not in UPDATE_MODES:
            raise ValueError(f"algorithm.update_mode must be one of {UPDATE_MODES}, got {update_mode!r}.")
        if symmetry_cfg is not None:
            raise ValueError(f"{type(self).__name__} uses PPO's symmetry slot for its own loss: no symmetry_cfg.")
        installed = importlib.metadata.version("rsl-rl-lib")
        if installed != SUPPORTED_RSL_RL_VERSION:
            warnings.warn(
                f"{type(self).__name__} relies on PPO.update() of rsl-rl-lib {SUPPORTED_RSL_RL_VERSION}, found"
                f" {installed}: check barlow_rsl/algorithms/aux_loss.py and run tests/test_barlow_algorithms.py."
            )
        super().__init__(*args, symmetry_cfg=None, **kwargs)
        if type(self.storage) is RolloutStorage:
            self.storage.__class__ = TrajectoryRolloutStorage  # the same batches, without per-trajectory copies
        self.aux_loss_coef = float(aux_loss_coef)
        self.symmetry = AuxLossSlot(self._batch_aux_loss, self.aux_loss_coef)  # type: ignore[assignment]
        self.update_mode_is_auto = update_mode == "auto"
        self.update_mode = auto_update_mode(self) if self.update_mode_is_auto else update_mode
        self.rollout_update = None
        if self.update_mode != "trajectories":
            self.rollout_update = RolloutUpdate(self, self.update_mode == "graph")

    def compile(self, mode: str | None = None) -> None:
        """PPO's (``construct_algorithm`` calls it, also without a mode); ``update_mode: auto`` with a compile mode
        falls back to rsl-rl's update (graphs cannot hold compiled models, and the rollout form with them was never
        measured). Prints the update mode that the run uses."""
        if mode and self.update_mode_is_auto and self.update_mode != "trajectories":
            self.update_mode, self.rollout_update = "trajectories", None  # RolloutRNN is rsl-rl's RNN outside it
        super().compile(mode)
        print(f"Update mode: {self.update_mode}{' (auto)' if self.update_mode_is_auto else ''}")

    def compute_aux_loss(self, obs: TensorDict) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Auxiliary loss on the valid samples of a mini-batch.

        Args:
            obs: Observations of the mini-batch, flat (batch ``[B]``; padding of recurrent batches removed), only the
                groups in :meth:`aux_obs_groups`.

        Returns:
            The scalar loss and a dict of scalar statistics (logged as ``Loss/<key>``).
        """
        raise NotImplementedError

    def aux_obs_groups(self) -> list[str]:
        """Observation groups :meth:`compute_aux_loss` reads."""
        raise NotImplementedError

    def update(self) -> dict[str, float]:
        """PPO's update; the slot's loss is renamed to :attr:`aux_loss_name` and its statistics added. With
        ``update_mode`` ``rollout`` or ``graph``, the same update in :class:`RolloutUpdate`'s form."""
        if self.rollout_update is not None:
            return self.rollout_update.update()
        slot: AuxLossSlot = self.symmetry  # type: ignore[assignment]
        slot.reset_stats()
        loss_dict = super().update()
        if slot.num_calls == 0:
            raise RuntimeError(
                "PPO.update() never called the auxiliary-loss slot: the rsl-rl version does not match"
                f" {SUPPORTED_RSL_RL_VERSION}, see barlow_rsl/algorithms/aux_loss.py."
            )
        loss_dict[self.aux_loss_name] = loss_dict.pop("symmetry")
        if slot.stat_sums:
            stats = torch.stack(list(slot.stat_sums.values())).cpu() / slot.num_calls  # one host sync
            loss_dict.update({key: float(value) for key, value in zip(slot.stat_sums, stats)})
        return loss_dict

    def _batch_aux_loss(self, batch: RolloutStorage.Batch) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Select the groups, drop the padding of recurrent mini-batches and call :meth:`compute_aux_loss`."""
        obs = batch.observations.select(*self.aux_obs_groups())  # type: ignore[union-attr]
        if batch.masks is not None:  # recurrent mini-batch: [T, n_traj] padded -> [T * N_mb] valid samples
            obs = unpad_trajectories(obs, batch.masks).flatten(0, 1)  # type: ignore[union-attr]
        return self.compute_aux_loss(obs)
