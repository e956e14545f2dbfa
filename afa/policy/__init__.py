"""The policy on top of a frozen PVR: poolings (``afa.policy.pooling``), the BC model and its checkpoint
(``afa.policy.model``), its attention maps (``afa.policy.attention``), training (``afa.policy.train``, the
``train`` rule) and its seed strategies (``afa.policy.seeds``).

Other stage families import what they need from this package (the model, its loader, its attention maps);
training is a stage of its own: only its in-memory learner (``TrainData``, ``fit``) is re-exported, for
stages that train small policies of their own (the SO-101 twin's diagnostic ladder).
"""

from afa.policy.attention import NO_ATTENTION_NOTE, as_numpy, frame_attention, upsample_attention
from afa.policy.model import Policy, check_features_match, load_policy, save_policy, truncated_normal
from afa.policy.train import TrainData, fit

__all__ = [
    "NO_ATTENTION_NOTE",
    "Policy",
    "TrainData",
    "as_numpy",
    "check_features_match",
    "fit",
    "frame_attention",
    "load_policy",
    "save_policy",
    "truncated_normal",
    "upsample_attention",
]
