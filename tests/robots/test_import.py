"""LeRobot dataset -> demos layout: checks before any job, and exact state/action values."""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
from conftest import CAMERA, OOD, STEPS, entry, tiny_frame

from afa.robots.importer import import_split, read_record
from afa.robots.source import RealDataset, RealDatasetError, check_source, parse_real_datasets


def test_check_source_reports_the_dataset_facts(tiny_so101):
    facts = check_source(RealDataset.from_dict(entry(tiny_so101)))
    assert facts["fps"] == 10 and facts["image_shape"] == [24, 32, 3]
    assert facts["state_names"][0] == "shoulder_pan.pos" and facts["action_dim"] == 6
    assert facts["episode_lengths"]["ood"] == {"4": STEPS, "5": STEPS}


@pytest.mark.parametrize(
    "change, message",
    [
        ({"camera": "observation.images.wrist"}, r"camera 'observation.images.wrist' is not in the dataset; "
                                                 r"its cameras are \['observation.images.front'\]"),
        ({"state_key": "observation.joints"}, "state_key 'observation.joints' is not a feature"),
        ({"action_key": "episode_index"}, "action_key 'episode_index' must be a 1-D float feature"),
        ({"fps": 30}, "the entry says fps 30 but the dataset was recorded at 10 fps"),
        ({"ood_episodes": [4, 9]}, r"ood_episodes \[9\] are not in the dataset"),
        ({"test_episodes": [2]}, r"episodes \[2\] are in both train_episodes and test_episodes"),
        ({"train_episodes": []}, "train_episodes is empty"),
        ({"masks": True}, "masks is true but .*afa_masks.h5 does not exist"),
        ({"name": "tiny-so101"}, "name 'tiny-so101' is invalid"),
        ({"root": None}, "give 'root'"),
        ({"camera": [CAMERA, CAMERA]}, "a list of distinct ones"),
        ({"camera": []}, "a list of distinct ones"),
        ({"camera": [CAMERA, "observation.images.wrist"]}, "camera 'observation.images.wrist' is not in the dataset"),
        ({"camera": [CAMERA, "observation.images.wrist"], "masks": True}, "masks are of one camera"),
    ],
)
def test_bad_entries_are_refused_with_a_message_naming_them(tiny_so101, change, message):
    with pytest.raises(RealDatasetError, match=message):
        parse_real_datasets([entry(tiny_so101, **change)])


def test_missing_dataset_and_zero_length_episode_and_camera_fps(tiny_so101, tmp_path):
    with pytest.raises(RealDatasetError, match="meta/info.json not found"):
        check_source(RealDataset.from_dict(entry(tmp_path / "nowhere")))
    bad = tmp_path / "bad"
    shutil.copytree(tiny_so101, bad)
    import pyarrow.parquet as pq

    [ep_file] = (bad / "meta" / "episodes").glob("chunk-*/file-*.parquet")
    table = pq.read_table(ep_file).to_pandas()
    table.loc[table["episode_index"] == 3, "length"] = 0
    table.to_parquet(ep_file)
    with pytest.raises(RealDatasetError, match=r"test_episodes \[3\] have zero frames"):
        check_source(RealDataset.from_dict(entry(bad)))
    info_path = bad / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info["features"][CAMERA]["info"]["video.fps"] = 30
    info_path.write_text(json.dumps(info))
    with pytest.raises(RealDatasetError, match="is at 30 fps but the dataset at 10 fps"):
        check_source(RealDataset.from_dict(entry(bad, train_episodes=[0])))
    info["features"][CAMERA]["info"]["video.fps"] = 10
    info["features"]["observation.images.wrist"] = {**info["features"][CAMERA], "shape": [24, 30, 3]}
    info_path.write_text(json.dumps(info))
    two = {"train_episodes": [0], "test_episodes": [], "camera": [CAMERA, "observation.images.wrist"]}
    with pytest.raises(RealDatasetError, match="the cameras placed side by side must have one size"):
        check_source(RealDataset.from_dict(entry(bad, **two)))
    info["features"]["observation.images.wrist"]["shape"] = [24, 32, 3]
    info_path.write_text(json.dumps(info))
    facts = check_source(RealDataset.from_dict(entry(bad, **two)))
    assert facts["image_shape"] == [24, 64, 3] and facts["views"] == 2 and facts["camera"] == facts["cameras"]
    one = check_source(RealDataset.from_dict(entry(bad, **{**two, "camera": [CAMERA]})))
    assert one["camera"] == CAMERA and one["views"] == 1
    with pytest.raises(RealDatasetError, match="used more than once"):
        parse_real_datasets([entry(tiny_so101), entry(tiny_so101)])


@pytest.mark.parametrize("split, episodes", [("train", [0, 1, 2]), ("ood", list(OOD))])
def test_import_writes_the_demos_layout_exactly(tiny_so101, tmp_path, split, episodes):
    ds = RealDataset.from_dict(entry(tiny_so101))
    out = tmp_path / f"tiny_so101-{split}.h5"
    stats = import_split(ds, split, out, progress=False)
    assert stats["n_frames"] == len(episodes) * STEPS
    with h5py.File(out, "r") as f:
        assert f["images"].shape == (len(episodes) * STEPS, 24, 32, 3) and f["images"].dtype == np.uint8
        assert "masks" not in f and "success" not in f
        assert f["episodes/source_index"][:].tolist() == episodes
        assert f["episodes/offsets"][:].tolist() == [k * STEPS for k in range(len(episodes) + 1)]
        for k, ep in enumerate(episodes):
            for t in range(STEPS):
                i = k * STEPS + t
                img, state, action = tiny_frame(ep, t, ep in OOD)
                assert f["episode"][i] == k and f["step"][i] == t
                np.testing.assert_array_equal(f["proprio"][i], state)  # exact: parquet float32
                np.testing.assert_array_equal(f["actions"][i], action)
                got = f["images"][i].astype(int)
                err = np.abs(got - img).mean()
                assert err < 8, err  # AV1 video at 24 x 32: measured per-frame mean |error| 2.2 to 6.4 of 255
                if t > 0:  # the frame decoded at step t is step t's, not its neighbour's
                    assert err < np.abs(got - tiny_frame(ep, t - 1, ep in OOD)[0]).mean()
        assert f.attrs["task"] == "tiny_so101" and f.attrs["fps"] == 10
    rec = read_record(out)
    assert rec["split"] == split and rec["episodes"] == episodes
    assert rec["action_names"][-1] == "gripper.pos" and rec["camera"] == CAMERA
