"""Closed-loop evaluation: the ``evaluate`` rule (``afa.evaluation.evaluate``) and the lockstep scheduler that
steps many rollouts' environments together and batches their PVR and policy forwards
(``afa.evaluation.lockstep``)."""
