"""Pre-trained visual representations (PVRs): registry, ViT and ResNet families, weights.

    from afa.pvr import create_pvr, list_pvrs
    pvr = create_pvr("efficientnet_lite0")          # weights from resources/weights or a PyPI package
    out = pvr.encode(images_uint8_bhwc)             # PVROutput(global_feat, tokens, attention)
    two = with_views(pvr, 2)                        # frames of two camera views side by side (afa.pvr.views)

The weights lock (preflight): ``read_lock(lock_path(manifest))`` is what the lock records;
``lock_state(name, weights_dir)`` says locked / unlocked / absent; ``verify_locked(name, weights_dir)``
also checks a present file against its pin (lock or manifest sha256), raising ChecksumError on a mismatch.
"""

from afa.pvr.base import PVR, Preprocessing, PVROutput
from afa.pvr.lock import LOCK_NAME, lock_path, read_lock
from afa.pvr.registry import (
    PVRSpec,
    create_pvr,
    get_spec,
    list_pvrs,
    register_pvr,
    weights_present,
    zoo_table_markdown,
)
from afa.pvr.views import SideBySide, with_views
from afa.pvr.weights import (
    ChecksumError,
    MissingWeightsError,
    UnsafeCheckpointError,
    fetch_weights,
    lock_state,
    verify_locked,
)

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
    "LOCK_NAME",
    "lock_path",
    "read_lock",
    "lock_state",
    "verify_locked",
    "ChecksumError",
    "MissingWeightsError",
    "UnsafeCheckpointError",
    "SideBySide",
    "with_views",
]
