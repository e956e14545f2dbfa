"""Pooling base class and registry.

A pooling maps the frozen PVR's output to one vector per frame:
``forward(tokens (B, L, C), global_feat (B, C)) -> (B, out_features)``.
Registry keys: ``global`` (the paper's "PVR"), ``ss``, ``tl``, ``afa``; the key is also the config value, the
wildcard value, the folder name and the key of the pooling's hyper-parameters in ``pooling_params``.
A pooling owns its facts: its display label, its place in the paper's order, where its attention comes from
and its hyper-parameters (its constructor's keyword arguments). A new pooling is one new file (a subclass
registered with ``@register_pooling``) imported in ``afa/policy/pooling/__init__.py``, plus its config entry.
The workflow reads the same facts from the source files without importing torch (``afa.core.pooling_catalog``),
so the decorator takes the name as a literal: ``@register_pooling("name")``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import nn

__all__ = ["Pooling", "register_pooling", "create_pooling", "list_poolings", "get_pooling", "check_params",
           "ATTENTION_SOURCES", "Grid"]

Grid = tuple[int, int]

_REGISTRY: dict[str, type[Pooling]] = {}

#: Where a pooling's attention over the local tokens comes from: none, the PVR's own (ViT CLS attention,
#: read from the feature cache), or a learned query of the pooling (returned by its forward).
ATTENTION_SOURCES = ("none", "pvr", "query")
#: Pooling names of earlier versions still accepted when loading checkpoints.
_ALIASES = {"pvr": "global"}


class Pooling(nn.Module):
    """Base class of every pooling.

    Attributes:
        name: registry key.
        in_features: channel count C of the PVR's tokens / global feature.
        grid: (h, w) of the local tokens (row-major, token index = i * w + j), or None.
        out_features: width D of the pooled vector (computed, never hard-coded).
        uses_tokens: False where only the global feature is read (the training stage then does not
            load the local tokens at all).
        attention_source: one of :data:`ATTENTION_SOURCES`; the attention analysis measures the poolings
            whose source is not ``none``.
        label: the name tables and figures use (the paper's: "PVR+AFA").
        paper_order: position in the paper's tables (lower first).
        last_attention: (B, heads, L) attention of the last forward run with ``return_attention=True``
            for poolings that have one (``afa``); None otherwise.
    """

    name: str = ""
    uses_tokens: bool = True
    attention_source: str = "none"
    label: str = ""
    paper_order: int = 100

    def __init__(self, in_features: int, grid: Grid | None) -> None:
        super().__init__()
        if int(in_features) <= 0:
            raise ValueError(f"pooling {self.name!r}: in_features must be positive, got {in_features}")
        self.in_features = int(in_features)
        self.grid: Grid | None = None if grid is None else (int(grid[0]), int(grid[1]))
        self.out_features: int = self.in_features
        self.last_attention: torch.Tensor | None = None

    # -- what a checkpoint needs to rebuild this module --------------------------------------------
    def extra_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of ``create_pooling`` that rebuild this module (plain values)."""
        return {}

    def check_tokens(self, num_tokens: int) -> None:
        """Raise ValueError if this pooling cannot read ``num_tokens`` local tokens (before training)."""
        if self.uses_tokens and self.grid is not None and self.grid[0] * self.grid[1] != num_tokens:
            raise ValueError(
                f"pooling {self.name!r}: {num_tokens} local tokens do not form the grid {self.grid} "
                f"({self.grid[0] * self.grid[1]} tokens)"
            )

    def pool(self, tokens: torch.Tensor | None, global_feat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Return (pooled (B, D), attention (B, heads, L) or None). Subclasses implement this."""
        raise NotImplementedError

    def forward(
        self, tokens: torch.Tensor | None, global_feat: torch.Tensor, return_attention: bool = False
    ) -> torch.Tensor:
        """Pool. Args: tokens (B, L, C) or None for ``global``; global_feat (B, C). Returns (B, out_features).

        With ``return_attention=True`` the attention weights (detached) are kept in ``last_attention``.
        """
        out, attn = self.pool(tokens, global_feat)
        if return_attention:
            self.last_attention = None if attn is None else attn.detach()
        return out


def register_pooling(name: str) -> Callable[[type[Pooling]], type[Pooling]]:
    """Class decorator: register a Pooling subclass under ``name`` (duplicates raise)."""

    def deco(cls: type[Pooling]) -> type[Pooling]:
        if name in _REGISTRY:
            raise ValueError(f"pooling {name!r} is already registered ({_REGISTRY[name].__name__})")
        if cls.attention_source not in ATTENTION_SOURCES:
            raise ValueError(f"pooling {name!r}: attention_source must be one of {ATTENTION_SOURCES}")
        cls.name = name
        cls.label = cls.label or f"PVR+{name.upper()}"
        _REGISTRY[name] = cls
        return cls

    return deco


def list_poolings() -> list[str]:
    """Registered pooling names, sorted."""
    return sorted(_REGISTRY)


def get_pooling(name: str) -> type[Pooling]:
    """The registered class of ``name`` (old names such as ``pvr`` map to their new ones)."""
    name = _ALIASES.get(name, name)
    if name not in _REGISTRY:
        raise ValueError(f"unknown pooling {name!r}; known poolings: {', '.join(list_poolings())}")
    return _REGISTRY[name]


def check_params(name: str, params: dict[str, Any]) -> None:
    """Raise ValueError unless ``params`` are keyword arguments of pooling ``name``'s constructor.

    Called at start-up on the config's ``pooling_params`` so a typo fails before any job.
    """
    import inspect

    cls = get_pooling(name)
    sig = inspect.signature(cls.__init__)
    allowed = [p for p in sig.parameters if p not in ("self", "in_features", "grid")]
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        raise ValueError(f"pooling_params.{name}: unknown argument(s) {unknown}; {cls.__name__} takes {allowed}")


def create_pooling(name: str, in_features: int, grid: Grid | list[int] | None = None, **kw: Any) -> Pooling:
    """Build the pooling ``name`` for tokens of width ``in_features`` on a ``grid`` (h, w).

    Raises:
        ValueError: unknown name (the message lists the known ones), or a pooling that cannot apply
            (e.g. ``ss``/``tl`` without a grid).
    """
    cls = get_pooling(name)
    if grid is not None:
        if len(grid) != 2 or int(grid[0]) <= 0 or int(grid[1]) <= 0:
            raise ValueError(f"pooling {name!r}: grid must be (h, w) with positive sizes, got {grid}")
        grid = (int(grid[0]), int(grid[1]))
    return cls(in_features, grid, **kw)
