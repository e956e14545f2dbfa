"""Shared helpers: each architecture is built once per test session (ViT-B builds are slow on 2 cores)."""

from __future__ import annotations

import copy
import dataclasses
import functools
import gc

import pytest
import torch

from afa.pvr import get_spec
from afa.pvr.registry import _wrap


@functools.lru_cache(maxsize=3)  # the last three architectures: the tests take an entry's siblings in a row
def _architecture(timm_name: str, kwargs: str, scaled_input: bool, scale_rule: str, name: str):
    return get_spec(name).build()


def random_pvr(name: str):
    """The entry's PVR with random weights (not loaded from any file): a fresh copy at every call.

    Entries sharing an architecture (five ViT-B/16s, seven ResNet-50s) copy one build: the weights
    differ from ``create_pvr(name, pretrained=False)``'s seeded ones, which the tests do not rely on.
    Only the last three builds are kept, not the copies: a copy per entry and a build per architecture held
    ~5.5 GB of the pytest process.
    """
    spec = get_spec(name)
    key = _key(name)
    first = next(n for n in _names() if _key(n) == key)
    return _wrap(spec, copy.deepcopy(_architecture(*key, first)), True, None)


def _key(name):
    s = get_spec(name)
    # the input step (VIP's scale rule differs from R3M's) is part of the built module
    return (s.timm_name, repr(sorted(s.timm_kwargs.items())), s.scaled_input, s.prep.scale_rule)


def _names():
    from afa.pvr import list_pvrs

    return list_pvrs()


@pytest.fixture
def built():
    """``built(name)``: the entry's PVR with random weights (its architecture built once per session).

    The test's copies are collected when it ends: a wrapped PVR is a reference cycle, which would otherwise
    wait for the next full collection (five ViT-B copies, 1.6 GB, outlived their tests)."""
    yield random_pvr
    gc.collect()


@pytest.fixture(scope="session")
def image():
    g = torch.Generator().manual_seed(0)
    return torch.randint(0, 256, (1, 224, 224, 3), dtype=torch.uint8, generator=g)


@pytest.fixture
def shallow(monkeypatch):
    """``shallow(name)``: make the entry build 2 blocks instead of 12 (ViT-B builds are slow on 2 cores).

    Key names, shapes, prefix tokens and the checkpoint filters are those of the full model; only the
    number of ``blocks.N`` entries differs. Returns the entry's PVR with random weights.
    """
    from afa.pvr import registry

    def fn(name):
        spec = registry.get_spec(name)
        spec = dataclasses.replace(spec, timm_kwargs={**spec.timm_kwargs, "depth": 2})
        monkeypatch.setitem(registry._REGISTRY, name, spec)
        return registry._wrap(spec, spec.build(), True, None)

    return fn


@pytest.fixture(scope="module", autouse=True)
def _free_builds():
    """A test file's builds are dropped when it ends: the worker that runs it goes on to other files."""
    yield
    _architecture.cache_clear()
    gc.collect()
