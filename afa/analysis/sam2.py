"""Robot and task-object masks from SAM2 (official ``sam2`` package), prompted from the simulator.

The paper extracted its masks with SAM2. Here the simulator's own segmentation is the default (it is exact);
this module gives the SAM2 route for comparison: SAM2.1 Hiera-T is built from the config bundled with the
``sam2`` package and its weights are read from a local file (nothing is downloaded). Prompts are made
automatically from a simulator label mask (one box plus the most interior point per connected component of
the robot and of the task objects), so that SAM2 only has to refine what the simulator already knows, and
its masks can be scored against the simulator's (:func:`mask_iou`).

``random_init=True`` builds the same network with random weights: only for tests and plumbing. Its masks are
meaningless, and every output made with it says ``random-init``.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "SAM2_CONFIG",
    "SAM2_CHECKPOINT",
    "SAM2_CHECKPOINT_URL",
    "Prompt",
    "prompts_from_sim_mask",
    "Sam2Segmenter",
    "mask_iou",
]

log = logging.getLogger(__name__)

#: Config bundled with the sam2 package (SAM2.1, Hiera tiny).
SAM2_CONFIG = "configs/sam2.1/sam2.1_hiera_t.yaml"
#: Where the pipeline expects the weights, and where they come from.
SAM2_CHECKPOINT = "resources/weights/sam2.1_hiera_tiny.pt"
SAM2_CHECKPOINT_URL = "https://dl.fbaipublicfiles.com/segment_anything_2/092824/sam2.1_hiera_tiny.pt"

#: Labels of ``afa.sim.metaworld.MASK_LABELS`` that are segmented (1 robot, 2 task objects).
FOREGROUND_LABELS: tuple[int, ...] = (1, 2)


@dataclass
class Prompt:
    """One SAM2 prompt for one connected component of one label.

    Attributes:
        label: simulator label the prompt stands for (1 robot, 2 object).
        points: ``(K, 2)`` float32 pixel coordinates ``(x, y)`` (column, row) of foreground clicks.
        point_labels: ``(K,)`` int32, 1 = foreground.
        box: ``(4,)`` float32 ``(x0, y0, x1, y1)`` pixel box around the component (exclusive right/bottom).
        area: component area in pixels.
    """

    label: int
    points: np.ndarray
    point_labels: np.ndarray
    box: np.ndarray
    area: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def prompts_from_sim_mask(
    mask: np.ndarray,
    labels: tuple[int, ...] = FOREGROUND_LABELS,
    max_components: int = 3,
    min_area: int = 4,
) -> list[Prompt]:
    """Build SAM2 prompts from a simulator label mask.

    For each label, the connected components of ``mask == label`` (8-connectivity) with at least
    ``min_area`` pixels are taken, largest first, at most ``max_components`` of them. Each gives one prompt:
    its bounding box and its most interior pixel (the maximum of the distance to the component's border),
    which always lies inside the component, even for thin or concave shapes.

    Args:
        mask: ``(H, W)`` integer labels (``afa.sim.metaworld.MASK_LABELS``: 0 scene, 1 robot, 2 object).
        labels: which labels to prompt for.
        max_components: components kept per label.
        min_area: smaller components (a few aliased pixels) are ignored.

    Returns:
        The prompts, in label order then decreasing area; empty if no label is visible.
    """
    from scipy import ndimage

    m = np.asarray(mask)
    if m.ndim != 2:
        raise ValueError(f"mask must be (H, W), got {m.shape}")
    prompts: list[Prompt] = []
    for lab in labels:
        comp, n = ndimage.label(m == lab, structure=np.ones((3, 3), bool))
        if n == 0:
            continue
        areas = np.bincount(comp.ravel(), minlength=n + 1)[1:]
        order = np.argsort(-areas, kind="stable")
        for ci in order[:max_components]:
            if areas[ci] < min_area:
                break
            region = comp == ci + 1
            # distance to the nearest pixel outside the component (pad so the image edge counts as outside
            # only as much as any other border: points stay away from image edges too)
            dist = ndimage.distance_transform_edt(np.pad(region, 1))[1:-1, 1:-1]
            r, c = np.unravel_index(np.argmax(dist), dist.shape)
            rows, cols = np.nonzero(region)
            box = np.array([cols.min(), rows.min(), cols.max() + 1, rows.max() + 1], dtype=np.float32)
            prompts.append(
                Prompt(
                    label=int(lab),
                    points=np.array([[c, r]], dtype=np.float32),
                    point_labels=np.ones(1, dtype=np.int32),
                    box=box,
                    area=int(areas[ci]),
                )
            )
    return prompts


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class Sam2Segmenter:
    """SAM2.1 Hiera-T image predictor built from the sam2 package's bundled config.

    Args:
        checkpoint: local weight file (the official ``sam2.1_hiera_tiny.pt``, a dict with key ``model``).
            ``None`` means :data:`SAM2_CHECKPOINT`.
        random_init: build with random weights instead (tests and plumbing only; outputs say so).
        device: torch device.
        threshold: SAM2's mask-logit threshold (its default, 0).

    Raises:
        FileNotFoundError: the checkpoint file is missing (naming it and where it comes from).

    Attributes:
        random_init, checkpoint (str or None), weights_sha256 (str or None), source (a short string for
        tables: ``"sam2.1_hiera_t:<sha256[:12]>"`` or ``"sam2.1_hiera_t:random-init"``).
    """

    def __init__(
        self,
        checkpoint: str | Path | None = None,
        random_init: bool = False,
        device: str = "cpu",
        threshold: float = 0.0,
    ) -> None:
        self.random_init = bool(random_init)
        self.checkpoint: str | None = None
        self.weights_sha256: str | None = None
        if not self.random_init:
            path = Path(checkpoint if checkpoint is not None else SAM2_CHECKPOINT)
            if not path.is_file():
                raise FileNotFoundError(
                    f"SAM2 checkpoint {path} is missing. Expected the official SAM2.1 Hiera-T weights "
                    f"'sam2.1_hiera_tiny.pt' from {SAM2_CHECKPOINT_URL} (facebookresearch/sam2, Apache-2.0), "
                    f"placed at {path}. Use mask_source='simulator' (the default) to run without it."
                )
            self.checkpoint = str(path)
            self.weights_sha256 = _sha256(path)
        import sam2  # noqa: F401  (initialises hydra's config search path for the bundled configs)
        from sam2.build_sam import build_sam2
        from sam2.sam2_image_predictor import SAM2ImagePredictor

        model = build_sam2(SAM2_CONFIG, ckpt_path=self.checkpoint, device=device, mode="eval")
        self.predictor = SAM2ImagePredictor(model, mask_threshold=threshold)
        tag = "random-init" if self.random_init else (self.weights_sha256 or "")[:12]
        self.source = f"sam2.1_hiera_t:{tag}"
        if self.random_init:
            log.warning("SAM2 built with random weights: its masks are for plumbing tests only")

    def segment_one(self, image: np.ndarray, prompts: list[Prompt]) -> np.ndarray:
        """Segment one ``(H, W, 3)`` uint8 image; returns ``(H, W)`` uint8 labels (0 where no prompt hit).

        Each prompt (box + interior point) gives one mask (``multimask_output=False``); masks are painted in
        label order, so a task object overrides the robot where the two overlap (objects are small and are
        what the gripper holds).
        """
        import torch

        img = np.ascontiguousarray(np.asarray(image, dtype=np.uint8))
        if img.ndim != 3 or img.shape[-1] != 3:
            raise ValueError(f"image must be (H, W, 3) uint8, got {img.shape}")
        out = np.zeros(img.shape[:2], dtype=np.uint8)
        if not prompts:
            return out
        with torch.inference_mode():
            self.predictor.set_image(img)
            for p in sorted(prompts, key=lambda q: q.label):
                masks, _, _ = self.predictor.predict(
                    point_coords=p.points, point_labels=p.point_labels, box=p.box, multimask_output=False
                )
                out[np.asarray(masks[0]) > 0] = p.label
        self.predictor.reset_predictor()
        return out

    def segment(self, images: np.ndarray, prompts: list[list[Prompt]]) -> np.ndarray:
        """Segment ``(N, H, W, 3)`` uint8 images with one prompt list per image -> ``(N, H, W)`` uint8."""
        if len(images) != len(prompts):
            raise ValueError(f"{len(images)} images but {len(prompts)} prompt lists")
        if len(images) == 0:
            return np.zeros((0, 0, 0), dtype=np.uint8)
        return np.stack([self.segment_one(im, pr) for im, pr in zip(images, prompts)])


def mask_iou(pred: np.ndarray, ref: np.ndarray, labels: tuple[int, ...] = FOREGROUND_LABELS) -> dict[str, float]:
    """IoU of predicted vs reference label masks (same shape, any leading axes, pooled over all pixels).

    Returns:
        ``{"robot": ..., "object": ..., "foreground": ...}`` for labels 1 and 2 and their union (NaN where
        a label is absent from both).
    """
    p, r = np.asarray(pred), np.asarray(ref)
    if p.shape != r.shape:
        raise ValueError(f"pred {p.shape} and ref {r.shape} differ")
    names = {1: "robot", 2: "object"}

    def iou(a: np.ndarray, b: np.ndarray) -> float:
        union = np.logical_or(a, b).sum()
        return float(np.logical_and(a, b).sum() / union) if union else float("nan")

    out = {names.get(lab, f"label{lab}"): iou(p == lab, r == lab) for lab in labels}
    out["foreground"] = iou(np.isin(p, labels), np.isin(r, labels))
    return out
