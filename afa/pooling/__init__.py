"""Poolings that turn a frozen PVR's tokens into one policy input vector (registry + one file each).

``create_pooling(name, in_features, grid, **kw)``, ``list_poolings()``; names: ``pvr`` (the PVR's global
feature), ``ss`` (Spatial Softmax), ``tl`` (TokenLearner v1.0), ``afa`` (Attentive Feature Aggregation).
"""

from afa.pooling import afa as _afa  # noqa: F401  (registers "afa")
from afa.pooling import pvr as _pvr  # noqa: F401  (registers "pvr")
from afa.pooling import spatial_softmax as _ss  # noqa: F401  (registers "ss")
from afa.pooling import token_learner as _tl  # noqa: F401  (registers "tl")
from afa.pooling.afa import AttentiveFeatureAggregation, afa_heads
from afa.pooling.base import Grid, Pooling, create_pooling, list_poolings, register_pooling
from afa.pooling.pvr import PVRPooling
from afa.pooling.spatial_softmax import SpatialSoftmax
from afa.pooling.token_learner import TokenLearner

__all__ = [
    "Pooling",
    "Grid",
    "register_pooling",
    "create_pooling",
    "list_poolings",
    "PVRPooling",
    "SpatialSoftmax",
    "TokenLearner",
    "AttentiveFeatureAggregation",
    "afa_heads",
]
