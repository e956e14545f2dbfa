"""A LeRobot dataset as a source of demonstrations: its config entry and the checks made before any job.

A ``real_datasets:`` entry of the pipeline's config names a LeRobot dataset (format v3.0: ``meta/info.json``,
``meta/episodes/``, ``data/``, ``videos/``), the keys of its camera, state and action, and which of its
episodes train the policy, which are held out in-domain and which are out-of-domain. ``check_source``
reads only ``meta/`` (JSON and parquet, without importing LeRobot or torch), so the Snakefile can refuse a
bad entry at start-up, each problem named with the fix.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

__all__ = ["SPLITS", "MASKS_FILE", "RealDataset", "RealDatasetError", "check_source", "source_info",
           "parse_real_datasets", "lerobot_home"]

#: Episode splits of a real dataset: training, held-out in-domain test, out-of-domain test.
SPLITS = ("train", "test", "ood")

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.]*$")  # no '-': '{name}-{split}' must split unambiguously
MASKS_FILE = "afa_masks.h5"  # simulator masks written beside an exported dataset (afa.robots.export)


class RealDatasetError(ValueError):
    """A real dataset entry does not match its dataset; the message names the entry, the problem and the fix."""


def lerobot_home() -> Path:
    """LeRobot's local dataset cache (``$HF_LEROBOT_HOME``, default ``~/.cache/huggingface/lerobot``)."""
    default = Path(os.getenv("HF_HOME", "~/.cache/huggingface")).expanduser() / "lerobot"
    return Path(os.getenv("HF_LEROBOT_HOME", default)).expanduser()


@dataclass(frozen=True)
class RealDataset:
    """One ``real_datasets:`` entry.

    Attributes:
        name: the pipeline's name for it (wildcard, folder and file name: letters, digits, '_' and '.').
        root: local folder of the dataset; None means LeRobot's cache folder of ``repo_id``.
        repo_id: the dataset's id (``user/name``); needed when ``root`` is not given.
        camera: the image feature the policy sees, e.g. ``observation.images.front``; or a list of several
            (the paper's two views), imported side by side and encoded view by view (``afa.pvr.views``).
        state_key, action_key: proprioception and action features (1-D float vectors).
        train_episodes, test_episodes, ood_episodes: LeRobot episode indices of each split (disjoint).
        fps: the frame rate the entry expects (None: take the dataset's).
        masks: read per-frame segmentation masks from ``<root>/afa_masks.h5`` (exported sim datasets).
    """

    name: str
    camera: str | tuple[str, ...]
    train_episodes: tuple[int, ...]
    test_episodes: tuple[int, ...] = ()
    ood_episodes: tuple[int, ...] = ()
    root: str | None = None
    repo_id: str | None = None
    state_key: str = "observation.state"
    action_key: str = "action"
    fps: int | None = None
    masks: bool = False

    def __post_init__(self) -> None:
        where = f"real_datasets entry {self.name!r}"
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise RealDatasetError(
                f"real_datasets: name {self.name!r} is invalid; use letters, digits, '_' and '.' "
                "(it becomes a file name, and '-' separates the split)"
            )
        if isinstance(self.camera, list | tuple):
            cams = tuple(self.camera)
            if not cams or not all(isinstance(c, str) and c for c in cams) or len(set(cams)) != len(cams):
                raise RealDatasetError(f"{where}: camera must be an image key or a list of distinct ones, got {cams}")
            object.__setattr__(self, "camera", cams[0] if len(cams) == 1 else cams)
        if self.masks and len(self.cameras) > 1:
            raise RealDatasetError(f"{where}: masks are of one camera; with cameras {list(self.cameras)} set masks: false")
        if not self.root and not self.repo_id:
            raise RealDatasetError(f"{where}: give 'root' (a local folder) or 'repo_id' (LeRobot's cache of it)")
        for split in SPLITS:
            eps = tuple(getattr(self, f"{split}_episodes"))
            if any(isinstance(e, bool) or not isinstance(e, int) or e < 0 for e in eps):
                raise RealDatasetError(f"{where}: {split}_episodes must be episode indices >= 0, got {list(eps)}")
            if len(set(eps)) != len(eps):
                raise RealDatasetError(f"{where}: {split}_episodes lists an episode twice: {list(eps)}")
            object.__setattr__(self, f"{split}_episodes", eps)
        if not self.train_episodes:
            raise RealDatasetError(f"{where}: train_episodes is empty; list the episodes that train the policy")
        for i, a in enumerate(SPLITS):
            for b in SPLITS[i + 1 :]:
                both = sorted(set(getattr(self, f"{a}_episodes")) & set(getattr(self, f"{b}_episodes")))
                if both:
                    raise RealDatasetError(f"{where}: episodes {both} are in both {a}_episodes and {b}_episodes")
        if self.fps is not None and (isinstance(self.fps, bool) or not isinstance(self.fps, int) or self.fps < 1):
            raise RealDatasetError(f"{where}: fps must be a positive integer or null, got {self.fps!r}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RealDataset:
        d = dict(d)
        for split in SPLITS:
            d[f"{split}_episodes"] = tuple(d.get(f"{split}_episodes") or ())
        return cls(**d)

    @property
    def cameras(self) -> tuple[str, ...]:
        """The camera keys, in the order their views are placed side by side."""
        return (self.camera,) if isinstance(self.camera, str) else tuple(self.camera)

    @property
    def path(self) -> Path:
        """The dataset's local folder."""
        if self.root:
            return Path(self.root).expanduser()
        return lerobot_home() / str(self.repo_id)

    @property
    def repo(self) -> str:
        """The repo id LeRobot is opened with (a local placeholder when only ``root`` is given)."""
        return self.repo_id or f"local/{self.name}"

    def episodes(self, split: str) -> tuple[int, ...]:
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; splits: {', '.join(SPLITS)}")
        return getattr(self, f"{split}_episodes")

    def splits(self) -> list[str]:
        """The splits that have episodes (train always does)."""
        return [s for s in SPLITS if self.episodes(s)]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["camera"] = self.camera if isinstance(self.camera, str) else list(self.camera)
        for split in SPLITS:
            d[f"{split}_episodes"] = list(d[f"{split}_episodes"])
        return d


def _episode_lengths(meta: Path) -> dict[int, int]:
    import pyarrow.parquet as pq

    files = sorted((meta / "episodes").glob("chunk-*/file-*.parquet"))
    lengths: dict[int, int] = {}
    for f in files:
        t = pq.read_table(f, columns=["episode_index", "length"]).to_pydict()
        lengths.update({int(e): int(n) for e, n in zip(t["episode_index"], t["length"])})
    return lengths


def source_info(ds: RealDataset) -> dict[str, Any]:
    """``meta/info.json`` of the dataset plus ``episode_lengths`` (from ``meta/episodes/``), unchecked."""
    root = ds.path
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        how = (
            f"download it first (`hf download --repo-type dataset {ds.repo_id} --local-dir {root}`) or set root"
            if not ds.root
            else "point root at the folder that holds meta/info.json (a LeRobot dataset, format v3.0)"
        )
        raise RealDatasetError(f"real_datasets entry {ds.name!r}: {info_path} not found; {how}")
    with open(info_path) as fh:
        info = json.load(fh)
    info["episode_lengths"] = _episode_lengths(root / "meta")
    return info


def _vector_feature(ds: RealDataset, feats: Mapping[str, Any], key: str, role: str) -> None:
    if key not in feats:
        vectors = sorted(k for k, v in feats.items() if v.get("dtype") not in ("video", "image", "string"))
        raise RealDatasetError(
            f"real_datasets entry {ds.name!r}: {role} {key!r} is not a feature of {ds.path}; "
            f"its vector features are {vectors}"
        )
    f = feats[key]
    if f.get("dtype") not in ("float32", "float64") or len(f.get("shape", ())) != 1:
        raise RealDatasetError(
            f"real_datasets entry {ds.name!r}: {role} {key!r} must be a 1-D float feature, "
            f"got dtype {f.get('dtype')!r} shape {f.get('shape')}"
        )


def _camera_shape(key: str, where: str, cam: Mapping[str, Any], fps: Any) -> list[int]:
    """The camera's (H, W, 3), after checking its fps and that it is RGB; (C, H, W) metadata is transposed."""
    cam_fps = (cam.get("info") or {}).get("video.fps")
    if cam_fps is not None and int(round(float(cam_fps))) != fps:
        raise RealDatasetError(f"{where}: camera {key!r} is at {cam_fps} fps but the dataset at {fps} fps")
    shape = list(cam.get("shape", ()))
    names = list(cam.get("names") or [])
    if len(shape) != 3:
        raise RealDatasetError(f"{where}: camera {key!r} has shape {shape}; expected (height, width, 3)")
    if names[:1] == ["channels"] or shape[0] == 3 and shape[-1] != 3:
        shape = [shape[1], shape[2], shape[0]]
    if shape[-1] != 3:
        raise RealDatasetError(f"{where}: camera {key!r} has {shape[-1]} channels; the PVRs take RGB")
    return shape


def _frame_shape(ds: RealDataset, where: str, feats: Mapping[str, Any], fps: Any) -> list[int]:
    """The imported frame's (H, W, 3): the camera's, or k cameras of one size side by side (H, k * W, 3)."""
    shapes = {key: _camera_shape(key, where, feats[key], fps) for key in ds.cameras}
    if len({tuple(v) for v in shapes.values()}) > 1:
        raise RealDatasetError(f"{where}: the cameras placed side by side must have one size, got {shapes}; "
                               "record them at one resolution or list one camera")
    h, w, c = next(iter(shapes.values()))
    return [h, w * len(shapes), c]


def _split_lengths(ds: RealDataset, where: str, lengths: Mapping[int, int]) -> dict[str, dict[int, int]]:
    """Per split, the length of each listed episode; fails on episodes the dataset lacks or that are empty."""
    per_split: dict[str, dict[int, int]] = {}
    for split in SPLITS:
        eps = ds.episodes(split)
        missing = [e for e in eps if e not in lengths]
        if missing:
            raise RealDatasetError(
                f"{where}: {split}_episodes {missing} are not in the dataset (it has episodes "
                f"0..{max(lengths) if lengths else -1}, {len(lengths)} in all)"
            )
        empty = [e for e in eps if lengths[e] < 1]
        if empty:
            raise RealDatasetError(f"{where}: {split}_episodes {empty} have zero frames; drop them from the list")
        per_split[split] = {e: lengths[e] for e in eps}
    return per_split


def _feature_names(feats: Mapping[str, Any], key: str) -> list[str]:
    """The names of a vector feature's entries (``{key}.{i}`` when the metadata has none of the right length)."""
    f = feats[key]
    n = f.get("names")
    if isinstance(n, dict):  # older writers: {"motors": [...]}
        n = next(iter(n.values()), None)
    dim = int(f["shape"][0])
    return [str(x) for x in n] if isinstance(n, list) and len(n) == dim else [f"{key}.{i}" for i in range(dim)]


def check_source(ds: RealDataset) -> dict[str, Any]:
    """Check an entry against its dataset's metadata; return the facts the import records.

    Refused, each with a message naming it: a missing dataset, a format other than v3.0, a camera that is
    not one of the dataset's image features, state/action keys that are missing or not 1-D float vectors,
    an fps other than the entry's (or a camera recorded at another fps), episode indices the dataset does
    not have, episodes of zero length, and ``masks: true`` without the masks file.

    Returns:
        dict: fps, camera, cameras (the list), views (their number), image_shape (H, W, 3) of the imported
        frame (H, k * W, 3 for k cameras side by side), state_names, action_names, state_dim, action_dim,
        episode_lengths of the listed episodes per split, robot_type, codebase_version.
    """
    info = source_info(ds)
    where = f"real_datasets entry {ds.name!r} ({ds.path})"
    version = str(info.get("codebase_version", ""))
    if not version.startswith("v3"):
        raise RealDatasetError(
            f"{where}: format {version!r}; this pipeline reads LeRobot format v3.0 (convert older datasets "
            "with LeRobot's `python -m lerobot.scripts.convert_dataset_v21_to_v30`)"
        )
    feats = info.get("features", {})
    cameras = sorted(k for k, v in feats.items() if v.get("dtype") in ("video", "image"))
    for key in ds.cameras:
        if key not in cameras:
            raise RealDatasetError(f"{where}: camera {key!r} is not in the dataset; its cameras are {cameras}")
    _vector_feature(ds, feats, ds.state_key, "state_key")
    _vector_feature(ds, feats, ds.action_key, "action_key")
    fps = info.get("fps")
    if ds.fps is not None and fps != ds.fps:
        raise RealDatasetError(f"{where}: the entry says fps {ds.fps} but the dataset was recorded at {fps} fps")
    shape = _frame_shape(ds, where, feats, fps)
    per_split = _split_lengths(ds, where, info["episode_lengths"])
    if ds.masks and not (ds.path / MASKS_FILE).is_file():
        raise RealDatasetError(f"{where}: masks is true but {ds.path / MASKS_FILE} does not exist; set masks: false")

    return {
        "fps": int(fps),
        "camera": ds.to_dict()["camera"],
        "cameras": list(ds.cameras),
        "views": len(ds.cameras),
        "image_shape": [int(v) for v in shape],
        "state_key": ds.state_key,
        "action_key": ds.action_key,
        "state_names": _feature_names(feats, ds.state_key),
        "action_names": _feature_names(feats, ds.action_key),
        "state_dim": int(feats[ds.state_key]["shape"][0]),
        "action_dim": int(feats[ds.action_key]["shape"][0]),
        "episode_lengths": {s: {str(e): n for e, n in v.items()} for s, v in per_split.items()},
        "robot_type": info.get("robot_type"),
        "codebase_version": version,
    }


def parse_real_datasets(entries: Sequence[Mapping[str, Any]]) -> list[RealDataset]:
    """Build and check every entry (names unique); raises RealDatasetError naming the first bad one."""
    out = [RealDataset.from_dict(e) for e in entries]
    names = [d.name for d in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise RealDatasetError(f"real_datasets: names {dup} are used more than once")
    for d in out:
        check_source(d)
    return out
