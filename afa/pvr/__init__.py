"""Pre-trained visual representations (PVRs): registry, ViT and ResNet families, weights.

    from afa.pvr import create_pvr, list_pvrs
    pvr = create_pvr("efficientnet_lite0")          # weights from resources/weights or a PyPI package
    out = pvr.encode(images_uint8_bhwc)             # PVROutput(global_feat, tokens, attention)
"""

from afa.pvr.base import PVR, Preprocessing, PVROutput
from afa.pvr.registry import (
    PVRSpec,
    create_pvr,
    get_spec,
    list_pvrs,
    register_pvr,
    weights_present,
    zoo_table_markdown,
)
from afa.pvr.weights import ChecksumError, MissingWeightsError, UnsafeCheckpointError, fetch_weights

__all__ = [
    "PVR",
    "PVROutput",
    "PVRSpec",
    "Preprocessing",
    "create_pvr",
    "get_spec",
    "list_pvrs",
    "register_pvr",
    "weights_present",
    "zoo_table_markdown",
    "fetch_weights",
    "ChecksumError",
    "MissingWeightsError",
    "UnsafeCheckpointError",
]
