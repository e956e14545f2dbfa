"""The policy on top of a frozen PVR: poolings (``afa.policy.pooling``), the BC model and its checkpoint
(``afa.policy.model``), its attention maps (``afa.policy.attention``), training (``afa.policy.train``, the
``train`` rule) and its seed strategies (``afa.policy.seeds``).

Other stage families import what they need from this package (the model, its loader, its attention maps);
training is a stage of its own and is not re-exported.
"""

from afa.policy.attention import NO_ATTENTION_NOTE, as_numpy, frame_attention, upsample_attention
from afa.policy.model import Policy, check_features_match, load_policy, save_policy, truncated_normal

__all__ = [
    "NO_ATTENTION_NOTE",
    "Policy",
    "as_numpy",
    "check_features_match",
    "frame_attention",
    "load_policy",
    "save_policy",
    "truncated_normal",
    "upsample_attention",
]
