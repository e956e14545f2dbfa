"""The in-memory learner of stage ``train`` (``TrainData``, ``fit``), for stages that train small policies of
their own (the SO-101 twin's diagnostic ladder, ``afa.robots.twin_state``).

A package of its own, not re-exported by ``afa.policy``: the modules that only load or run policies do not
import the training code, so editing it changes their code hashes (and reruns their jobs) no more than before.
"""

from afa.policy.train import TrainData, fit

__all__ = ["TrainData", "fit"]
