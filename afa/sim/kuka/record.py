"""The pushing twin's demonstrations and its expert's success rate: the tabletop kit's recorder
(``afa.sim.tabletop.record``) on this world (``afa.sim.kuka.WORLD``).

``record_demos`` writes a LeRobot v3.0 dataset: ``lbr_iiwa_joint_1.pos`` ... ``lbr_iiwa_joint_7.pos`` in
degrees, ``observation.images.top`` / ``.front`` (lossless PNG frames by default, as the SO-101 twin's
``twin.video: false``), 10 fps, ``robot_type`` ``kuka_iiwa14``; ``afa_masks.h5`` beside it (``masks_fine``:
2 block, 3 target, 4 distractor). ``python -m afa.sim.kuka.record --n 100`` prints the expert's success rate.
"""

from __future__ import annotations

import os
from typing import Any

from afa.sim import tabletop
from afa.sim.kuka.assets import JOINTS
from afa.sim.kuka.env import FPS, MASK_LABELS, KukaSim
from afa.sim.kuka.expert import Expert
from afa.sim.kuka.layout import POS_TOL, YAW_TOL_DEG, sample_layout
from afa.sim.kuka.scene import CAMERAS
from afa.sim.tabletop import World, register_world

TASK = "push the red block onto the green target"
ROBOT_TYPE = "kuka_iiwa14"
MAX_STEPS = 150
#: The paper's Table II, planar-pushing column (success in %): {(pooling, domain): score}.
PAPER_TABLE_II_PUSH = {("global", "id"): 80.0, ("afa", "id"): 80.0, ("global", "ood"): 0.0, ("afa", "ood"): 100.0}


def _row(result: dict) -> dict:
    return {"pos_error": round(result["pos_error"], 5), "yaw_error_deg": round(result["yaw_error_deg"], 3)}


def _table_extras(grp) -> dict:
    return {"median_pos_error_mm": 1000 * float(grp["pos_error"].median())}


WORLD = register_world(World(
    name="kuka", dataset="kuka_push", title="KUKA iiwa 14 planar pushing", joints=JOINTS, cameras=CAMERAS,
    task=TASK, robot_type=ROBOT_TYPE, mask_labels=MASK_LABELS, make_sim=KukaSim, make_expert=Expert,
    sample_layout=sample_layout, result_columns=("pos_error", "yaw_error_deg"), row=_row, fps=FPS,
    demo_max_steps=MAX_STEPS, max_steps=MAX_STEPS, strip_every=15, paper=PAPER_TABLE_II_PUSH,
    table_extras=_table_extras,
    caption="Table II counterpart, planar pushing: closed-loop success on the simulated KUKA LBR iiwa 14 (block "
            f"within {100 * POS_TOL:.0f} cm and {YAW_TOL_DEG:.0f} degrees of the target at the end; success in %; "
            "n = seeds x rollouts).",
    paper_note="Paper: the real KUKA, 10 ID / 16 OOD rollouts."))

__all__ = ["run_expert", "record_demos", "expert_success"]


def _world() -> World:
    return WORLD


def run_expert(sim: Any, layout: Any, max_steps: int = 150, on_step: Any = None) -> tuple[float, int]:
    """:func:`afa.sim.tabletop.run_expert` on the pushing twin."""
    return tabletop.run_expert(_world(), sim, layout, max_steps, on_step)


def expert_success(n: int = 100, domain: str = "id", seed: int = 0, max_steps: int = 150) -> dict[str, Any]:
    """:func:`afa.sim.tabletop.expert_success` on the pushing twin."""
    return tabletop.expert_success(_world(), n, domain, seed, max_steps)


def record_demos(root: str | os.PathLike, n_episodes: int = 60, video: bool = False, **kw: Any) -> dict[str, Any]:
    """:func:`afa.sim.tabletop.record_demos` on the pushing twin (lossless PNG frames by default)."""
    return tabletop.record_demos(_world(), root, n_episodes, video=video, **kw)


if __name__ == "__main__":
    from afa.sim.tabletop.cli import main

    main("kuka")
