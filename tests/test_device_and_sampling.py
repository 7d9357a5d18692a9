"""Device names as a torch user writes them, and the host-sync-free action sampler."""

from __future__ import annotations

import pytest
import torch
from rsl_rl.modules import GaussianDistribution

from barlow_rsl.modules import SyncFreeGaussianDistribution
from tron1_env.utils.config import ConfigError
from tron1_env.utils.device import resolve_device


@pytest.mark.parametrize("name", ["cpu", torch.device("cpu")])
def test_cpu_device_names(name):
    assert resolve_device(name) == torch.device("cpu")


@pytest.mark.parametrize("name, message", [("tpu", "Unknown device 'tpu'"), ("meta", "Unsupported device 'meta'")])
def test_bad_device_names_are_named(name, message):
    with pytest.raises(ConfigError, match=message):
        resolve_device(name)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the message of a machine without a GPU")
@pytest.mark.parametrize("name", ["cuda", "cuda:1", torch.device("cuda")])
def test_cuda_without_a_gpu_says_so(name):
    with pytest.raises(ConfigError, match="no CUDA GPU: use --device cpu"):
        resolve_device(name)


def test_sync_free_sampler_draws_the_same_gaussian():
    torch.manual_seed(0)
    reference, ours = GaussianDistribution(3, init_std=0.7), SyncFreeGaussianDistribution(3, init_std=0.7)
    mean = torch.tensor([[0.5, -1.0, 2.0]]).expand(200_000, 3)
    reference.update(mean)
    ours.update(mean)
    samples = ours.sample()
    assert not samples.requires_grad
    torch.testing.assert_close(samples.mean(0), mean[0], atol=0.01, rtol=0)
    torch.testing.assert_close(samples.std(0), torch.full((3,), 0.7), atol=0.01, rtol=0)
    torch.testing.assert_close(ours.log_prob(samples), reference.log_prob(samples))
