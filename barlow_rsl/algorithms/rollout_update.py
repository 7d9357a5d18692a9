"""PPO's recurrent update over whole env rollouts: static shapes, no host synchronisation, optionally CUDA graphs.

rsl-rl's recurrent update cuts the rollout into padded trajectories, so every mini-batch has its own number of
trajectories (a dynamic shape), and it reads four losses and the KL test back to the host in every mini-batch. On a
GPU that makes learning host-bound: ~20 ms per mini-batch of which the GPU is busy a fraction (docs/benchmarks.md).

Here a mini-batch is rsl-rl's env chunk ``[T, num_envs // num_mini_batches]`` as it is stored, and the recurrent
models run over it with their hidden state reset where trajectories start
(:func:`barlow_rsl.modules.rollout_rnn.run_with_resets`): the same samples, initial states and gradients as rsl-rl's
padded trajectories. The losses are rsl-rl 5.5.1's (``PPO.update``), the KL-adaptive learning rate is a device
tensor that Adam reads, and the loss statistics are summed on the device and read once per update. With every shape
static, each of the ``num_mini_batches`` steps (forward, backward, gradient clipping, Adam) is captured once in a
CUDA graph and replayed ``num_learning_epochs`` times per update (``update_mode: graph``).

``tests/test_rollout_update.py`` checks the eager form against rsl-rl's own update (parameters, optimizer state,
learning rate and losses after whole updates), and ``tests/test_barlow_cuda.py`` the graphs against the eager form.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Literal, get_args

import torch
from rsl_rl.modules import RNN
from tensordict import TensorDict

from barlow_rsl.modules.rollout_rnn import RolloutHidden, RolloutRNN

UpdateMode = Literal["auto", "trajectories", "rollout", "graph"]
"""``algorithm.update_mode``: the fastest that applies (:func:`auto_update_mode`), rsl-rl's own update over padded
trajectories, the rollout form here (eager), or the rollout form replayed from CUDA graphs."""
UPDATE_MODES: tuple[str, ...] = get_args(UpdateMode)


def rollout_form_unsupported(alg) -> str | None:
    """Why the rollout form cannot run ``alg``'s update (a sentence), or ``None`` where it can."""
    if not (alg.actor.is_recurrent or alg.critic.is_recurrent):
        return "algorithm.update_mode 'rollout'/'graph' is for recurrent models; use 'trajectories'."
    if alg.rnd:
        return "algorithm.update_mode 'rollout'/'graph' does not support RND; use 'trajectories'."
    if not isinstance(alg.optimizer, torch.optim.Adam):
        return ("algorithm.update_mode 'rollout'/'graph' needs optimizer 'adam' or 'adamw' (a learning rate on the"
                f" device), got {type(alg.optimizer).__name__}.")
    return None


def auto_update_mode(alg) -> str:
    """``update_mode: auto``: ``graph`` on one CUDA device, ``rollout`` on the CPU, ``trajectories`` on several GPUs
    or where the rollout form does not apply. The fastest of the three where each was measured (docs/benchmarks.md:
    learning 0.17 / 0.34 / 0.59 s per iteration graph / trajectories / rollout on an H200; 0.36 rollout against 0.47
    trajectories on a 2-core CPU)."""
    if rollout_form_unsupported(alg):
        return "trajectories"
    if torch.device(alg.device).type == "cuda":
        return "trajectories" if alg.is_multi_gpu else "graph"
    return "rollout"


class RolloutUpdate:
    """The update of an :class:`~barlow_rsl.algorithms.AuxLossPPO` in the rollout form (see the module docstring).

    Args:
        alg: The algorithm; its recurrent models' ``rnn`` modules take :class:`RolloutRNN` in place.
        use_graphs: Capture each mini-batch step in a CUDA graph (after one eager update, which initialises the
            optimizer state). Needs a CUDA device, one process and uncompiled models. The algorithm's Python numbers
            (clip parameter, loss coefficients, desired KL, Adam's betas) are fixed at capture; the learning rate is
            not (a device tensor).
    """

    def __init__(self, alg, use_graphs: bool) -> None:
        reason = rollout_form_unsupported(alg)
        if reason:
            raise ValueError(reason)
        if use_graphs and (torch.device(alg.device).type != "cuda" or alg.is_multi_gpu):
            raise ValueError(f"algorithm.update_mode 'graph' needs one CUDA device, got {alg.device}"
                             f"{' on several processes' if alg.is_multi_gpu else ''}; use 'rollout' there.")
        for model in (alg._raw_actor, alg._raw_critic):
            if model.is_recurrent:
                if not isinstance(model.rnn, RNN):
                    raise TypeError(f"{type(model).__name__}.rnn is not an rsl_rl.modules.RNN.")
                model.rnn.__class__ = RolloutRNN
        self.alg = alg
        self.use_graphs = use_graphs
        self.learning_rate = torch.tensor(float(alg.learning_rate), device=alg.device)
        self.graphs: list[torch.cuda.CUDAGraph] | None = None
        self._captured_for: tuple[int, ...] = ()
        self.advantages: torch.Tensor | None = None  # buffers of _load_rollout
        self.sums: torch.Tensor | None = None  # the loss statistics of an update, summed over its mini-batches
        self.stat_names: list[str] = []
        self.updates = 0

    def update(self) -> dict[str, float]:
        """One PPO update of the stored rollout; the losses of :meth:`AuxLossPPO.update`."""
        alg, storage = self.alg, self.alg.storage
        if storage.num_transitions_per_env < 2:
            raise ValueError("algorithm.update_mode 'rollout'/'graph' needs num_steps_per_env >= 2.")
        if self.use_graphs and alg.actor is not alg._raw_actor:
            raise ValueError("algorithm.update_mode 'graph' does not work with train.torch_compile_mode; unset one.")
        self._load_rollout()
        self.learning_rate.fill_(alg.learning_rate)
        if self.sums is not None:
            self.sums.zero_()
        with self._device_learning_rate():
            if self.use_graphs and self.updates == 0:
                self._warm_up()
            else:
                if self.use_graphs and (self.graphs is None or self._captured_for != self._graph_inputs()):
                    self._capture()  # first replayed update, or a tensor the graphs read was replaced
                for _ in range(alg.num_learning_epochs):
                    for i in range(alg.num_mini_batches):
                        if self.graphs:
                            self.graphs[i].replay()
                        else:
                            self._step(i)
        self.updates += 1
        means = self.sums / (alg.num_learning_epochs * alg.num_mini_batches)
        *means, alg.learning_rate = torch.cat([means, self.learning_rate.view(1)]).tolist()  # the one host sync
        obs = storage.observations.flatten(0, 1)
        alg.actor.update_normalization(obs)
        alg.critic.update_normalization(obs)
        storage.clear()
        return dict(zip(self.stat_names, means))

    def _load_rollout(self) -> None:
        """Copy into this object's buffers, at fixed addresses (the graphs replay against them), what the steps
        read from the storage and the storage does not keep in place as plain tensors: the advantages
        (``compute_returns`` assigns a new tensor every iteration), the trajectory starts (from the dones) and the
        recorded hidden states (allocated in the rollout's inference mode, whose views autograd refuses to save)."""
        storage = self.alg.storage
        saved = (storage.saved_hidden_state_a, storage.saved_hidden_state_c)
        if self.advantages is None:
            self.advantages = torch.zeros_like(storage.advantages)
            self.starts = torch.zeros(storage.dones.shape[:2], dtype=torch.bool, device=storage.dones.device)
            self.hidden_states = tuple(None if s is None else [torch.zeros_like(t) for t in s] for s in saved)
        self.chunk = storage.num_envs // self.alg.num_mini_batches
        self.advantages.copy_(storage.advantages)
        self.starts[0] = True
        self.starts[1:] = storage.dones[:-1].squeeze(-1).bool()
        for buffers, recorded in zip(self.hidden_states, saved):
            for buffer, state in zip(buffers or [], recorded or []):
                buffer.copy_(state)

    @contextmanager
    def _device_learning_rate(self):
        """The optimizer reads :attr:`learning_rate` (a tensor; ``capturable`` on CUDA) during the update and
        Python floats otherwise, so checkpoints keep rsl-rl's format."""
        optimizer, lr = self.alg.optimizer, self.learning_rate
        groups = optimizer.param_groups
        for group in groups:
            group["lr"], group["capturable"] = lr, lr.is_cuda
        if lr.is_cuda:  # capturable Adam counts its steps on the device (a loaded checkpoint has them on the CPU)
            for state in optimizer.state.values():
                if "step" in state:
                    state["step"] = state["step"].to(lr.device, torch.float32)
        try:
            yield
        finally:
            for group in groups:
                group["lr"], group["capturable"] = float(lr), False

    def _warm_up(self) -> None:
        """The first update, eager on a side stream (CUDA graphs' rule): the optimizer state and the autograd
        buffers exist before capture."""
        stream = torch.cuda.Stream(device=self.alg.device)
        stream.wait_stream(torch.cuda.current_stream(self.alg.device))
        with torch.cuda.stream(stream):
            for _ in range(self.alg.num_learning_epochs):
                for i in range(self.alg.num_mini_batches):
                    self._step(i)
        torch.cuda.current_stream(self.alg.device).wait_stream(stream)

    def _capture(self) -> None:
        """One graph per mini-batch (env chunk), sharing one memory pool: each step's inputs and results live in
        the storage, the parameters, the optimizer state and this object's buffers."""
        self.graphs = []
        pool = None
        for i in range(self.alg.num_mini_batches):
            graph = torch.cuda.CUDAGraph()
            self.alg.optimizer.zero_grad(set_to_none=True)
            try:
                with torch.cuda.graph(graph, pool=pool):
                    self._step(i)
            except RuntimeError as err:
                raise RuntimeError(f"Capturing the update of mini-batch {i} in a CUDA graph failed ({err}); "
                                   "train.algorithm.update_mode=rollout runs the same update eagerly.") from err
            pool = graph.pool()
            self.graphs.append(graph)
        self._captured_for = self._graph_inputs()

    def _graph_inputs(self) -> tuple[int, ...]:
        """Identities of the tensors the graphs read whose owners may replace them instead of writing in place: the
        optimizer state (``load_state_dict``), the models' buffers (rsl-rl's ``EmpiricalNormalization`` assigns a
        new ``_std`` at every update, so with ``obs_normalization`` the steps are captured again every update) and
        parameters, and the storage."""
        alg = self.alg
        models = (alg._raw_actor, alg._raw_critic)
        tensors = [t for m in models for t in (*m.parameters(), *m.buffers())]
        tensors += [t for state in alg.optimizer.state.values() for t in state.values()]
        return (id(alg.storage), *(id(t) for t in tensors))

    def _step(self, i: int) -> None:
        """Forward, backward, gradient clipping and Adam on env chunk ``i``; the losses are added to :attr:`sums`."""
        alg = self.alg
        loss, stats = self._losses(i)
        alg.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if alg.is_multi_gpu:
            alg.reduce_parameters()
        torch.nn.utils.clip_grad_norm_(alg.actor.parameters(), alg.max_grad_norm)
        torch.nn.utils.clip_grad_norm_(alg.critic.parameters(), alg.max_grad_norm)
        alg.optimizer.step()
        terms = torch.stack([term.detach().float() for term in stats.values()])
        if self.sums is None:  # first step, eager
            self.stat_names = ["value", "surrogate", "entropy", alg.aux_loss_name, *list(stats)[4:]]
            self.sums = torch.zeros_like(terms)
        self.sums += terms

    def _losses(self, i: int) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The total loss of env chunk ``i`` (rsl-rl 5.5.1's PPO loss + the auxiliary loss) and its terms, all
        ``[T, chunk]`` samples valid; adapts :attr:`learning_rate` from the KL as rsl-rl does, on the device."""
        alg, storage = self.alg, self.alg.storage
        envs = slice(i * self.chunk, (i + 1) * self.chunk)
        obs: TensorDict = storage.observations[:, envs]  # type: ignore[assignment]
        advantages = self.advantages[:, envs].squeeze(-1)
        if alg.normalize_advantage_per_mini_batch:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        with torch.autocast(torch.device(alg.device).type, torch.bfloat16, enabled=alg.use_mixed_precision,
                            cache_enabled=False):
            alg.actor(obs, **self._recurrence(alg._raw_actor, self.hidden_states[0], envs), stochastic_output=True)
            log_prob = alg.actor.get_output_log_prob(storage.actions[:, envs])
            values = alg.critic(obs, **self._recurrence(alg._raw_critic, self.hidden_states[1], envs))
            entropy = alg.actor.output_entropy.mean()
            if alg.desired_kl is not None and alg.schedule == "adaptive":
                with torch.no_grad():
                    old = tuple(p[:, envs] for p in storage.distribution_params)
                    self._adapt_learning_rate(alg.actor.get_kl_divergence(old, alg.actor.output_distribution_params))

            ratio = torch.exp(log_prob - storage.actions_log_prob[:, envs].squeeze(-1))
            surrogate = torch.max(-advantages * ratio,
                                  -advantages * ratio.clamp(1.0 - alg.clip_param, 1.0 + alg.clip_param)).mean()
            old_values, returns = storage.values[:, envs], storage.returns[:, envs]
            value_loss = (values - returns).pow(2)
            if alg.use_clipped_value_loss:
                clipped = old_values + (values - old_values).clamp(-alg.clip_param, alg.clip_param)
                value_loss = torch.max(value_loss, (clipped - returns).pow(2))
            value_loss = value_loss.mean()
            loss = surrogate + alg.value_loss_coef * value_loss - alg.entropy_coef * entropy

            trains_aux = alg.aux_loss_coef != 0.0  # with 0, computed for the statistics only
            with torch.set_grad_enabled(trains_aux and torch.is_grad_enabled()):
                aux_loss, aux_stats = alg.compute_aux_loss(obs.select(*alg.aux_obs_groups()).flatten(0, 1))
            if trains_aux:
                loss = loss + alg.aux_loss_coef * aux_loss
        return loss, {"value": value_loss, "surrogate": surrogate, "entropy": entropy, "aux": aux_loss, **aux_stats}

    def _recurrence(self, model, recorded: list[torch.Tensor] | None, envs: slice) -> dict:
        """The keyword arguments that make a recurrent rsl-rl model run over the rollout (none for others)."""
        if not model.is_recurrent:
            return {}
        if recorded is None:
            raise RuntimeError("The storage holds no hidden states: collect a rollout before updating.")
        starts = self.starts[:, envs]
        return {"masks": starts, "hidden_state": RolloutHidden(starts, tuple(s[:, :, envs] for s in recorded))}

    def _adapt_learning_rate(self, kl: torch.Tensor) -> None:
        """rsl-rl's rule (÷1.5 above twice the desired KL, ×1.5 below half of it, within [1e-5, 1e-2]) on the
        device tensor :attr:`learning_rate`; with several GPUs the KL is their mean (rsl-rl's all-reduce)."""
        alg, lr = self.alg, self.learning_rate
        kl_mean = kl.mean()
        if alg.is_multi_gpu:
            torch.distributed.all_reduce(kl_mean, op=torch.distributed.ReduceOp.SUM)
            kl_mean = kl_mean / alg.gpu_world_size
        lower = (lr / 1.5).clamp(min=1e-5)
        higher = (lr * 1.5).clamp(max=1e-2)
        raise_lr = (kl_mean < alg.desired_kl / 2.0) & (kl_mean > 0.0)
        lr.copy_(torch.where(kl_mean > alg.desired_kl * 2.0, lower, torch.where(raise_lr, higher, lr)))
