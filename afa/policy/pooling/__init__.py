"""Poolings that turn a frozen PVR's tokens into one policy input vector (registry + one file each).

``create_pooling(name, in_features, grid, **kw)``, ``list_poolings()``, ``get_pooling(name)``; names:
``global`` (the PVR's global feature; "PVR" in tables), ``ss`` (Spatial Softmax), ``tl`` (TokenLearner v1.0),
``afa`` (Attentive Feature Aggregation). Adding a pooling: a new module in this folder with a registered
subclass of ``Pooling`` (every module here is imported, so it registers itself) and its entry in the config's
``pooling_params`` (docs/design.md has a worked example).
"""

import importlib
import pkgutil

from afa.policy.pooling.afa import AttentiveFeatureAggregation, afa_heads
from afa.policy.pooling.base import (
    ATTENTION_SOURCES,
    Grid,
    Pooling,
    check_params,
    create_pooling,
    get_pooling,
    list_poolings,
    register_pooling,
)
from afa.policy.pooling.global_feature import GlobalFeature
from afa.policy.pooling.spatial_softmax import SpatialSoftmax
from afa.policy.pooling.token_learner import TokenLearner

for _mod in pkgutil.iter_modules(__path__):  # every pooling module registers its pooling on import
    importlib.import_module(f"{__name__}.{_mod.name}")

__all__ = [
    "ATTENTION_SOURCES",
    "Pooling",
    "Grid",
    "register_pooling",
    "create_pooling",
    "get_pooling",
    "check_params",
    "list_poolings",
    "GlobalFeature",
    "SpatialSoftmax",
    "TokenLearner",
    "AttentiveFeatureAggregation",
    "afa_heads",
]
