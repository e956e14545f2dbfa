"""The SO-101 twin's demonstrations and its expert's success rate: the tabletop kit's recorder
(``afa.sim.tabletop.record``) on this world (``afa.sim.so101.WORLD``).

``record_demos`` writes the LeRobot v3.0 dataset ``lerobot-record`` would write for a real SO-101:
``shoulder_pan.pos`` ... ``gripper.pos`` in the follower's units, ``observation.images.top`` / ``.wrist``,
10 fps, ``robot_type`` ``so101_follower``; ``afa_masks.h5`` beside it (``masks_fine``: 2 box, 3 can,
4 distractor). ``python -m afa.sim.so101.record --n 100`` prints the expert's success rate.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from afa.sim import tabletop
from afa.sim.so101.assets import JOINTS
from afa.sim.so101.env import FPS, MASK_LABELS, TwinSim
from afa.sim.so101.expert import Expert
from afa.sim.so101.layout import sample_layout
from afa.sim.so101.scene import CAMERAS
from afa.sim.tabletop import World, register_world

TASK = "pick up the blue box and place it in the tin can"
#: The paper's Table II (success in %, SO-101 pick and place, DINOv3): {(pooling, domain): score}.
PAPER_TABLE_II = {("global", "id"): 87.5, ("afa", "id"): 85.0, ("global", "ood"): 17.5, ("afa", "ood"): 75.0}


def _row(result: dict) -> dict:
    return {"lifted": int(result["lifted"]), "placed": int(result["placed"])}


def _table_extras(grp) -> dict:
    return {"lifted": float(grp["lifted"].mean()), "success": float((grp["score"] == 1.0).mean() * 100)}


WORLD = register_world(World(
    name="twin", dataset="so101_twin", title="SO-101 pick and place", joints=JOINTS, cameras=CAMERAS, task=TASK,
    robot_type="so101_follower", mask_labels=MASK_LABELS, make_sim=TwinSim, make_expert=Expert,
    sample_layout=sample_layout, result_columns=("lifted", "placed"), row=_row, noise_joints=5, fps=FPS,
    demo_max_steps=80, max_steps=60, strip_every=6, paper=PAPER_TABLE_II, table_extras=_table_extras,
    caption="Table II counterpart: closed-loop success on the simulated SO-101 twin (pick 0.5 + place 0.5; mean "
            "score in %; n = seeds x rollouts).",
    paper_note="Paper: DINOv3 on the real SO-101, 20 rollouts, one seed."))

__all__ = ["run_expert", "record_demos", "expert_success"]


def _world() -> World:
    return WORLD


def run_expert(sim: Any, layout: Any, max_steps: int, on_step: Any = None, noise_deg: float = 0.0,
               rng: np.random.Generator | None = None) -> tuple[float, int]:
    """:func:`afa.sim.tabletop.run_expert` on the SO-101 twin."""
    return tabletop.run_expert(_world(), sim, layout, max_steps, on_step, noise_deg, rng)


def expert_success(n: int = 100, domain: str = "id", seed: int = 0, max_steps: int = 80,
                   noise_deg: float = 0.0) -> dict[str, Any]:
    """:func:`afa.sim.tabletop.expert_success` on the SO-101 twin."""
    return tabletop.expert_success(_world(), n, domain, seed, max_steps, noise_deg)


def record_demos(root: str | os.PathLike, n_episodes: int = 60, **kw: Any) -> dict[str, Any]:
    """:func:`afa.sim.tabletop.record_demos` on the SO-101 twin (AV1 videos by default, as lerobot-record)."""
    return tabletop.record_demos(_world(), root, n_episodes, **kw)


if __name__ == "__main__":
    from afa.sim.tabletop.cli import main

    main("twin")
