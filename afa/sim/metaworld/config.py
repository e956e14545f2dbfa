"""Names and typed configuration of the visuomotor environments (no MetaWorld / MuJoCo import here).

The workflow validates task and camera names at start-up through this module, so it must stay cheap to
import.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from afa.core.utils import stable_hash

__all__ = ["TASKS", "CAMERAS", "SPLITS", "MASK_LABELS", "TASK_OBJECTS", "EnvConfig", "layout_seed", "eval_layout_index"]

#: The paper's 10 MetaWorld tasks (v3 names; the paper used v2).
TASKS: tuple[str, ...] = (
    "assembly-v3",
    "bin-picking-v3",
    "box-close-v3",
    "button-press-wall-v3",
    "coffee-pull-v3",
    "disassemble-v3",
    "drawer-open-v3",
    "peg-insert-side-v3",
    "pick-place-wall-v3",
    "shelf-place-v3",
)

#: Cameras defined in MetaWorld's Sawyer scene.
CAMERAS: tuple[str, ...] = (
    "corner",
    "corner2",
    "corner3",
    "corner4",
    "topview",
    "behindGripper",
    "gripperPOV",
)

#: Cameras whose raw render is upside down (rotated 180 degrees to make it upright).
UPSIDE_DOWN_CAMERAS: frozenset[str] = frozenset({"corner", "corner2", "corner3", "corner4"})

#: Layout splits: demonstrations ("train"), evaluation rollouts ("eval") and validation demonstrations ("val").
SPLITS: tuple[str, ...] = ("train", "eval", "val")
#: (bit 62, bit 30) of a layout seed for each split: train and eval seeds are those of the two-split encoding.
_SPLIT_BITS: dict[str, tuple[int, int]] = {"train": (0, 0), "eval": (1, 0), "val": (0, 1)}

#: Per-pixel labels of the simulator masks.
MASK_LABELS: dict[int, str] = {0: "scene", 1: "robot", 2: "object"}

#: The objects of interaction of each task (MuJoCo body names; a body's children count with it): what the
#: robot grasps, pushes or pulls, the bodies the task moves. The paper's mask is "the robot arm and objects of
#: interaction", so everything fixed is scene: walls (button-press-wall, pick-place-wall), the shelf, bins,
#: the box that the lid closes, the peg the nut goes on, the box with the hole, the button's housing, the
#: drawer's case and the coffee machine (whose button moves but is not part of coffee-pull).
#: ``tests/sim/metaworld/test_masks.py`` checks every name against the MuJoCo model of its task.
TASK_OBJECTS: dict[str, frozenset[str]] = {
    "assembly-v3": frozenset({"asmbly_peg"}),  # the round nut (root body RoundNut)
    "bin-picking-v3": frozenset({"objA"}),
    "box-close-v3": frozenset({"top_link"}),  # the lid
    "button-press-wall-v3": frozenset({"button"}),
    "coffee-pull-v3": frozenset({"mug"}),
    "disassemble-v3": frozenset({"asmbly_peg"}),
    "drawer-open-v3": frozenset({"drawer_link"}),  # the sliding drawer, not its case
    "peg-insert-side-v3": frozenset({"peg"}),
    "pick-place-wall-v3": frozenset({"obj"}),
    "shelf-place-v3": frozenset({"obj"}),
}


@dataclass(frozen=True)
class EnvConfig:
    """How one task is simulated and rendered.

    Args:
        task: MetaWorld v3 task name (one of ``TASKS``).
        camera: camera name (one of ``CAMERAS``).
        image_size: side of the square rendered image in pixels.
        shadows: render shadows and reflections (full quality); off is ~4x cheaper on a CPU renderer.
            Lighting perturbations switch shadows on regardless (they are most of the effect).
        multisample: 4x multisample anti-aliasing of the offscreen buffer.
    """

    task: str
    camera: str = "corner"
    image_size: int = 224
    shadows: bool = True
    multisample: bool = False

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"unknown task {self.task!r}; valid tasks: {', '.join(TASKS)}")
        if self.camera not in CAMERAS:
            raise ValueError(f"unknown camera {self.camera!r}; valid cameras: {', '.join(CAMERAS)}")
        if not isinstance(self.image_size, int) or not 16 <= self.image_size <= 480:
            raise ValueError(f"image_size must be an int in [16, 480], got {self.image_size!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def layout_seed(task: str, split: str, index: int) -> int:
    """The seed of the object layout of episode ``index`` of ``split`` for ``task``.

    Injective in (task, split, index) for index < 2**30: bits 62 and 30 code the split (train 00, eval 10,
    val 01), bits 31-61 are a hash of the task and bits 0-29 the index, so no two splits share a seed
    (validation demonstrations never see a training or an evaluation layout). Fits an int64.
    """
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(SPLITS)}")
    if not 0 <= int(index) < 2**30:
        raise ValueError(f"episode index must be in [0, 2**30), got {index}")
    hi, lo = _SPLIT_BITS[split]
    return (hi << 62) | (stable_hash("layout", task) << 31) | (lo << 30) | int(index)


#: Bits of the rollout in an evaluation layout index (the policy's seed takes the bits above).
_ROLLOUT_BITS = 16


def eval_layout_index(seed: int, rollout: int) -> int:
    """The ``"eval"`` episode index of rollout ``rollout`` of a policy trained with ``seed``.

    ``seed << 16 | rollout``: injective in (seed, rollout), so the layouts of a task are a function of
    (task, seed, rollout). Every pooling (and every PVR) of one seed meets the same layouts at the same
    rollout index (the pairing of the paired differences), while different seeds meet different layouts, so
    the seed bootstrap sees layout variance in every domain, in-domain included. Seed 0 keeps the layouts
    ``0, 1, ...`` (the analysis frames, which use seed 0's scenes, still show evaluation rollouts).

    Raises:
        ValueError: seed not in [0, 2**14) or rollout not in [0, 2**16).
    """
    seed, rollout = int(seed), int(rollout)
    if not 0 <= rollout < 2**_ROLLOUT_BITS:
        raise ValueError(f"rollout index must be in [0, {2**_ROLLOUT_BITS}), got {rollout}; lower eval.n_rollouts")
    if not 0 <= seed < 2 ** (30 - _ROLLOUT_BITS):
        raise ValueError(f"seed must be in [0, {2 ** (30 - _ROLLOUT_BITS)}) for the evaluation layouts, got {seed}; "
                         "use smaller training seeds")  # fmt: skip
    return (seed << _ROLLOUT_BITS) | rollout
