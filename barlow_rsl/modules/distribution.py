"""rsl-rl's Gaussian action distribution, sampled without a host synchronisation."""

from __future__ import annotations

import torch
from rsl_rl.modules import GaussianDistribution


class SyncFreeGaussianDistribution(GaussianDistribution):
    """:class:`rsl_rl.modules.GaussianDistribution` whose :meth:`sample` never waits for the GPU.

    ``torch.distributions.Normal.sample`` calls ``torch.normal(mean, std)``, which checks ``std >= 0`` on the host:
    one device-to-host synchronisation per policy step (argument validation is already off in rsl-rl). Here a sample
    is ``mean + std * eps`` with ``eps ~ N(0, I)`` (``Normal.rsample``), the same distribution without the check;
    the std is clamped to ``std_range`` (positive) by the parent anyway.
    """

    def sample(self) -> torch.Tensor:
        """A sample of the current distribution, [batch, output_dim], without gradient."""
        with torch.no_grad():
            return self._distribution.rsample()  # type: ignore[union-attr]
