"""How the seeds of one (PVR, pooling, task) train side by side: one interface, two strategies.

``StackedSeeds`` stacks the seeds' parameters (``torch.func.stack_module_state``) and runs one vmapped
``functional_call`` over their own minibatches; Adam's update is elementwise, so one Adam over the stacked
tensors is exactly one Adam per seed. ``SequentialSeeds`` steps the seeds one after another in the same
process (faster on a CPU: bench/README.md). Both expose the same three operations, so the training loop
(:func:`afa.policy.train.fit`) has no branch on the strategy:

- ``step(inputs, lr) -> (S,) losses``: one optimiser step of every seed on its own minibatch;
- ``predict_shared(inputs) -> (S, B, A)``: every seed's prediction on one shared batch (validation);
- ``policies() -> list[Policy]``: the trained modules, one per seed.

Each seed's randomness (initial weights, minibatch order) comes only from that seed, so a seed trained
with others matches the seed trained alone up to floating-point summation order (batched kernels may
accumulate in another order in the last bits; tests bound the difference).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import torch

__all__ = ["SeedStrategy", "StackedSeeds", "SequentialSeeds", "make_strategy"]

Inputs = tuple[Any, torch.Tensor, torch.Tensor, torch.Tensor]  # tokens or None, global, proprio, actions


class SeedStrategy:
    def __init__(self, policies: Sequence[Any], lr: float, weight_decay: float) -> None:
        self._policies = list(policies)

    def step(self, inputs: Sequence[Inputs], lr: float) -> torch.Tensor:
        raise NotImplementedError

    def predict_shared(self, tok: Any, g: torch.Tensor, pr: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def policies(self) -> list[Any]:
        return self._policies


class SequentialSeeds(SeedStrategy):
    """One Adam per seed; the seeds step one after another."""

    def __init__(self, policies: Sequence[Any], lr: float, weight_decay: float) -> None:
        super().__init__(policies, lr, weight_decay)
        self.opts = [torch.optim.Adam(p.parameters(), lr=lr, weight_decay=weight_decay) for p in self._policies]

    def step(self, inputs: Sequence[Inputs], lr: float) -> torch.Tensor:
        out = []
        for p, o, (tok, g, pr, a) in zip(self._policies, self.opts, inputs, strict=True):
            for group in o.param_groups:
                group["lr"] = lr
            loss = ((p(tok, g, pr) - a) ** 2).mean()
            o.zero_grad(set_to_none=True)
            loss.backward()
            o.step()
            out.append(loss.detach())
        return torch.stack(out)

    @torch.no_grad()
    def predict_shared(self, tok: Any, g: torch.Tensor, pr: torch.Tensor) -> torch.Tensor:
        return torch.stack([p(tok, g, pr) for p in self._policies])


class StackedSeeds(SeedStrategy):
    """The seeds' parameters stacked along a leading axis; one vmapped forward and one Adam for all."""

    def __init__(self, policies: Sequence[Any], lr: float, weight_decay: float) -> None:
        from torch.func import functional_call, stack_module_state

        super().__init__(policies, lr, weight_decay)
        self.params, self.buffers = stack_module_state(self._policies)
        base = copy.deepcopy(self._policies[0]).to("meta")
        self._one = lambda p, b, tok, g, pr: functional_call(base, (p, b), (tok, g, pr))
        self.opt = torch.optim.Adam(list(self.params.values()), lr=lr, weight_decay=weight_decay)

    def _forward(self, tok: Any, g: torch.Tensor, pr: torch.Tensor, shared: bool) -> torch.Tensor:
        from torch.func import vmap

        d = None if shared else 0
        return vmap(self._one, in_dims=(0, 0, None if tok is None else d, d, d))(self.params, self.buffers, tok, g, pr)

    def step(self, inputs: Sequence[Inputs], lr: float) -> torch.Tensor:
        for group in self.opt.param_groups:
            group["lr"] = lr
        tok = None if inputs[0][0] is None else torch.stack([x[0] for x in inputs])
        g, pr, a = (torch.stack([x[i] for x in inputs]) for i in (1, 2, 3))
        losses = ((self._forward(tok, g, pr, shared=False) - a) ** 2).mean(dim=(1, 2))  # (S,) each seed's MSE
        self.opt.zero_grad(set_to_none=True)
        losses.sum().backward()  # d(sum)/d(seed k's params) = d(loss_k)/d(params_k)
        self.opt.step()
        return losses.detach()

    @torch.no_grad()
    def predict_shared(self, tok: Any, g: torch.Tensor, pr: torch.Tensor) -> torch.Tensor:
        return self._forward(tok, g, pr, shared=True)

    def policies(self) -> list[Any]:
        """Seed k's slice of every stacked tensor copied back into its own module."""
        with torch.no_grad():
            for k, p in enumerate(self._policies):
                for name, t in p.named_parameters():
                    t.copy_(self.params[name][k])
                for name, t in p.named_buffers():
                    t.copy_(self.buffers[name][k])
        return self._policies


def make_strategy(policies: Sequence[Any], lr: float, weight_decay: float, stacked: bool) -> SeedStrategy:
    return (StackedSeeds if stacked else SequentialSeeds)(policies, lr, weight_decay)
