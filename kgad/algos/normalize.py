"""Observation normalisation (``algo.obs_norm``): the first layer of a learner's networks.

Why ours stays beside TorchRL's ``VecNorm`` / ``ObservationNorm``: those are env transforms, so the
statistics would live in each collector worker's env, apart from the policy; here they are part
of the policy, so one state dict (and the logged MLflow model) carries them to workers and replay.

What the field uses (Stable-Baselines3's ``VecNormalize``, cleanrl's ``NormalizeObservation``):
``(obs - mean) / sqrt(var + eps)``, clipped to ``[-clip, clip]``, with the running mean and
variance of every observation the learner has collected so far. Here the statistics are buffers
of an ``nn.Module`` shared by the actor and the critic(s), so they travel with the policy's
weights to the collection workers and with ``policy.pt``, and the evaluation applies the same map
without a separate file. They are updated once per collected batch, before the batch's update
(parallel merge of the batch's moments into the running ones, Chan et al. 1979), and frozen in
between.
"""

from __future__ import annotations

import torch
from torch import nn


class ObsNorm(nn.Module):
    """``obs -> clip((obs - mean) / sqrt(var + eps), -clip, clip)`` over the last dimension.

    Starts as the identity map on the mean (mean 0, variance 1, count 0); :meth:`update` merges a
    batch of observations into the statistics.
    """

    running_mean: torch.Tensor
    running_var: torch.Tensor
    count: torch.Tensor

    def __init__(self, dim: int, clip: float = 10.0, eps: float = 1e-8) -> None:
        super().__init__()
        self.clip, self.eps = float(clip), float(eps)
        self.register_buffer("running_mean", torch.zeros(dim))
        self.register_buffer("running_var", torch.ones(dim))
        self.register_buffer("count", torch.zeros(()))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return ((obs - self.running_mean) / torch.sqrt(self.running_var + self.eps)).clamp(-self.clip, self.clip)

    @torch.no_grad()
    def update(self, obs: torch.Tensor) -> None:
        """Merge the moments of ``obs`` (any leading shape) into the running ones."""
        x = obs.reshape(-1, obs.shape[-1]).to(self.running_mean.dtype)
        n = float(x.shape[0])
        if n == 0:
            return
        batch_mean, batch_var = x.mean(0), x.var(0, unbiased=False)
        total = self.count + n
        delta = batch_mean - self.running_mean
        if float(self.count) == 0.0:
            self.running_mean.copy_(batch_mean)
            self.running_var.copy_(batch_var)
        else:
            m2 = self.running_var * self.count + batch_var * n + delta.pow(2) * self.count * n / total
            self.running_mean.add_(delta * n / total)
            self.running_var.copy_(m2 / total)
        self.count.copy_(total)
