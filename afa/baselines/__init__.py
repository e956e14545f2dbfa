"""LeRobot's own policies (ACT, Diffusion Policy) as baselines beside the PVR poolings (``afa.baselines.policies``).

A family of its own on floor 1 (it imports only ``afa.core`` and ``afa.io``): the rules that train and
evaluate a baseline depend on this code and LeRobot's, not on the poolings', so editing a pooling reruns no
baseline. The closed-loop evaluation is ``afa.evaluation.baselines``.
"""

from afa.baselines.policies import (
    BASELINE_PVR,
    BASELINES,
    META_FILE,
    RESNET18_FILE,
    baseline_label,
    is_baseline,
    load_baseline,
    train_baseline,
    train_command,
)

__all__ = ["BASELINES", "BASELINE_PVR", "META_FILE", "RESNET18_FILE", "baseline_label", "is_baseline",
           "load_baseline", "train_baseline", "train_command"]
