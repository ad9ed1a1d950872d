"""Start a new policy at the zero action: its mean-action layer zeroed.

A residual agent's action corrects its prior (:mod:`wmr_gym.sb3.prior`), so with
this layer zeroed the untrained agent drives exactly as its law does, and training
starts from the law rather than from the law plus a small random correction (the
initialization of residual policy learning). The gradient of the zeroed layer's
weights is the product of the loss gradient and the hidden features, which are not
zero, so the layer learns from the first update; the layers below it get a gradient
once it has moved. Exploration is unchanged: the log standard deviation is another
parameter.
"""

from __future__ import annotations

from typing import Any

__all__ = ["zero_action_head", "mean_action_layers"]


def _last_linear(module: Any) -> Any:
    """The last linear layer of ``module`` (``module`` itself if it is one:
    ``modules()`` yields the module first)."""
    import torch

    layers = [m for m in module.modules() if isinstance(m, torch.nn.Linear)]
    if not layers:
        raise ValueError(f"{type(module).__name__}: has no linear layer to zero")
    return layers[-1]


def mean_action_layers(model: Any) -> list[Any]:
    """The linear layers that output ``model``'s mean action: PPO's ``action_net``,
    SAC's ``actor.mu``, the last linear layer of TD3's ``actor.mu`` and of its
    target actor's (which starts as a copy of the actor)."""
    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO, A2C: the Gaussian's mean
        return [_last_linear(policy.action_net)]
    actors = [policy.actor] + ([policy.actor_target] if hasattr(policy, "actor_target") else [])
    return [_last_linear(actor.mu) for actor in actors]


def zero_action_head(model: Any) -> None:
    """Zero the weights and biases of ``model``'s mean-action layers
    (:func:`mean_action_layers`): its deterministic action is then 0 for every
    observation (SAC's and TD3's ``tanh`` of 0 is the middle of the box)."""
    import torch

    with torch.no_grad():
        for layer in mean_action_layers(model):
            layer.weight.zero_()
            if layer.bias is not None:
                layer.bias.zero_()
