"""A third tabletop world built from the kit alone (docs/design.md, "Adding a third world"): a two-link arm
that touches a box. Its own parts are written here, as a world's folder would hold them (model, layout,
simulator, expert, description); everything else (the simulator base, the layout pieces and the 20 items, the
scene helpers, the recorder and LeRobot's writer, the robot class, the rollout loop, the table) is the kit's.

The test records two demonstrations through LeRobot's writer, reads them back as LeRobot does, closes the
loop on the world's robot with its expert, and rolls a policy trained on the recording out through the
rollout loop into the Table II writer.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from afa.sim import tabletop  # noqa: E402
from afa.sim.tabletop import layout as kit_layout  # noqa: E402
from afa.sim.tabletop import scene as kit_scene  # noqa: E402

JOINTS = ("pan", "elbow")
LINK = 0.15  # both links (m)
TIP_RADIUS = 0.012
BOX_HALF = 0.02
BOX_RADIUS = 0.2  # the box's distance from the base
BOX_ARC_DEG = (-40.0, 40.0)
HOME_DEG = (-70.0, 110.0)
MASK_LABELS = {0: "scene", 1: "robot", 2: "box", 3: "distractor"}
H = W = 32


# -- the world's model (what afa/sim/<world>/assets.py and scene.py would hold) ---------------------------
def build_model():
    import mujoco

    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    kit_scene.configure_render(spec)
    world = spec.worldbody
    kit_scene.add_floor_and_key_light(world, 2.0, (0.2, 0.0, 1.5))
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.4, 0.4, 0.02], pos=[0.1, 0, -0.02],
                   rgba=[0.7, 0.6, 0.45, 1])
    upper = world.add_body(name="upper", pos=[0, 0, 0.03])
    lower = upper.add_body(name="lower", pos=[LINK, 0, 0])
    for body, joint in ((upper, "pan"), (lower, "elbow")):
        body.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], range=[-170, 170],
                       armature=0.01, damping=0.5)
        body.add_geom(name=f"{joint}_link", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, LINK, 0, 0],
                      size=[0.01, 0, 0], rgba=[0.9, 0.9, 0.92, 1], mass=0.1, contype=0, conaffinity=0)
        act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gaintype, act.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0], act.biasprm[1], act.biasprm[2] = 20.0, -20.0, -1.0
        act.ctrllimited, act.ctrlrange = mujoco.mjtLimited.mjLIMITED_TRUE, np.deg2rad([-170, 170])
    lower.add_geom(name="tip", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[TIP_RADIUS, 0, 0], pos=[LINK, 0, 0],
                   rgba=[0.9, 0.2, 0.2, 1], contype=0, conaffinity=0)
    box = world.add_body(name="box", pos=[BOX_RADIUS, 0, BOX_HALF])
    box.add_geom(name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[BOX_HALF] * 3, rgba=[0.1, 0.3, 0.9, 1],
                 contype=0, conaffinity=0)
    world.add_camera(name="top", pos=[0.12, 0, 0.75], xyaxes=[0, -1, 0, 1, 0, 0], fovy=35)
    kit_scene.add_items(spec, world)
    return spec.compile()


def geom_groups(model):
    import mujoco

    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(model.ngeom)]
    pick = {"robot": [i for i, n in enumerate(names) if n in ("pan_link", "elbow_link", "tip")],
            "box": [names.index("box")], "items": [i for i, n in enumerate(names) if n.startswith("item")]}
    return {k: np.asarray(v, np.int64) for k, v in pick.items()}


# -- the world's layout (afa/sim/<world>/layout.py) ------------------------------------------------------
@dataclass(frozen=True)
class Layout:
    domain: str
    seed: int
    rollout: int
    box_angle: float
    light: kit_layout.Light = kit_layout.Light()
    items: tuple[kit_layout.PlacedItem, ...] = field(default_factory=tuple)

    @property
    def box_xy(self) -> np.ndarray:
        return BOX_RADIUS * np.array([np.cos(self.box_angle), np.sin(self.box_angle)])


def sample_layout(domain: str, seed: int, rollout: int) -> Layout:
    kit_layout.check_domain(domain, "touch")
    kit_layout.check_scene_index(seed=seed, rollout=rollout)
    angle = float(np.deg2rad(np.random.default_rng([7, seed, rollout]).uniform(*BOX_ARC_DEG)))
    box_xy = BOX_RADIUS * np.array([np.cos(angle), np.sin(angle)])

    def spots(rng):
        r, a = rng.uniform(0.1, 0.35, kit_layout.N_CANDIDATES), rng.uniform(-np.pi, np.pi, kit_layout.N_CANDIDATES)
        return r * np.cos(a), r * np.sin(a)

    def clear(xy, radius, placed):
        gap = kit_layout.CLEARANCE + radius
        path = kit_layout.segment_distance(xy, ((np.zeros(2), box_xy),))
        return path >= gap + BOX_HALF * 1.5 and np.linalg.norm(xy) >= gap + 0.05 and \
            kit_layout.clear_of_placed(xy, radius, placed)

    rng = np.random.default_rng([8, kit_layout.DOMAINS.index(domain), seed, rollout])
    items, light = kit_layout.distractors_and_light(domain, rng, lambda g: kit_layout.place_items(g, spots, clear))
    return Layout(domain, seed, rollout, angle, light, items)


# -- the world's simulator, score and expert (env.py, expert.py) ----------------------------------------
class TouchSim(tabletop.TabletopSim):
    mask_groups = ("robot", "box", "items")
    label = "touch arm"

    def __init__(self, height: int = 224, width: int = 224):
        model = build_model()
        super().__init__(model, JOINTS, geom_groups(model), height, width, fps=10)
        self.tip_geom = model.geom("tip").id

    def home(self):
        return np.asarray(HOME_DEG)

    def apply_layout(self, layout: Layout) -> None:
        import mujoco

        mujoco.mj_resetData(self.model, self.data)
        kit_scene.apply_items_and_light(self.model, layout)
        self.model.body("box").pos[:2] = layout.box_xy
        mujoco.mj_forward(self.model, self.data)

    def gap(self) -> float:
        """The tip's distance (m) from the box's side, in the table's plane."""
        tip = self.data.geom_xpos[self.tip_geom][:2]
        return float(np.abs(tip - self.layout.box_xy).max() - BOX_HALF - TIP_RADIUS)

    def score(self) -> float:
        return float(self.gap() < 0.005)

    def result(self):
        return {**super().result(), "gap_mm": 1000 * self.gap()}


def touch_angles(xy: np.ndarray) -> np.ndarray:
    """The two-link arm's joint angles (deg, elbow positive) that put the tip at ``xy``."""
    r = float(np.linalg.norm(xy))
    elbow = np.arccos(np.clip((r * r - 2 * LINK * LINK) / (2 * LINK * LINK), -1, 1))
    pan = np.arctan2(xy[1], xy[0]) - elbow / 2
    return np.rad2deg([pan, elbow])


class Expert:
    """Aims the tip at the box's near side, at most 12 degrees a step; done once it touches."""

    def __init__(self, sim: TouchSim):
        self.sim = sim
        box = sim.layout.box_xy
        self.goal = touch_angles(box * (1 - (BOX_HALF + TIP_RADIUS) / np.linalg.norm(box)))

    @property
    def done(self) -> bool:
        return self.sim.score() == 1.0

    def act(self) -> np.ndarray:
        q = self.sim.joints
        return q + np.clip(self.goal - q, -12.0, 12.0)


WORLD = tabletop.register_world(tabletop.World(
    name="touch", dataset="touch_box", title="two-link arm touching a box", joints=JOINTS, cameras=("top",),
    task="touch the blue box", robot_type="afa_touch_arm", mask_labels=MASK_LABELS, make_sim=TouchSim,
    make_expert=Expert, sample_layout=sample_layout, result_columns=("gap_mm",),
    row=lambda res: {"gap_mm": round(res["gap_mm"], 2)}, object_labels=(2,), demo_max_steps=30, max_steps=12,
    caption="Touching a box: closed-loop success of a two-link arm (the kit's test world; n = seeds x rollouts).",
    paper_note="Not in the paper."))


# -- the tests ---------------------------------------------------------------------------------------
def _robots_conftest():
    """tests/robots/conftest.py (its ``import_features_train`` runs the real branch as its rules do)."""
    import importlib.util
    import sys

    name = "afa_tests_robots_conftest"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).parents[2] / "robots" / "conftest.py")
        sys.modules[name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[name])
    return sys.modules[name]


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    root = tmp_path_factory.mktemp("touch") / WORLD.dataset
    stats = tabletop.record_demos(WORLD, root, n_episodes=2, height=H, width=W, video=False)
    return root, stats


def test_the_kit_finds_the_world_and_its_expert_touches_the_box():
    assert tabletop.get_world("touch") is WORLD and "touch" in tabletop.list_worlds()
    assert WORLD.columns == ("pvr", "pooling", "seed", "domain", "rollout", "score", "gap_mm", "steps")
    assert sample_layout("ood", 0, 3) == sample_layout("ood", 0, 3) and sample_layout("ood", 0, 3).items
    assert sample_layout("id", 0, 3).box_angle == sample_layout("ood", 0, 3).box_angle
    with pytest.raises(ValueError, match="unknown touch domain"):
        sample_layout("night", 0, 0)
    rates = tabletop.expert_success(WORLD, n=6, domain="ood")
    assert rates["success_rate"] == 1.0 and rates["mean_steps"] < WORLD.demo_max_steps
    with TouchSim(H, W) as sim:  # the box's mask is where the box is drawn; the home pose does not touch
        sim.reset(sample_layout("id", 0, 0))
        labels = sim.masks("top")
        assert {0, 1, 2} <= set(np.unique(labels).tolist()) and sim.score() == 0.0
        assert (sim.render("top")[labels == 2].mean(axis=0) @ [-1, -1, 2]) > 0  # blue


def test_two_demonstrations_through_lerobots_writer(recording):
    import h5py
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from afa.robots.importer import _hwc_uint8

    root, stats = recording
    assert stats["episodes"] == 2 and stats["tries"] == 2 and stats["layout_rollouts"] == [0, 1]
    ds = LeRobotDataset(f"local/{WORLD.dataset}", root=root, return_uint8=True)
    assert ds.meta.total_episodes == 2 and len(ds) == stats["frames"] and ds.meta.robot_type == "afa_touch_arm"
    assert ds.meta.features["action"]["names"] == ["pan.pos", "elbow.pos"] and ds.meta.fps == 10
    assert ds[0]["task"] == "touch the blue box" and tuple(ds[0]["observation.images.top"].shape) == (3, H, W)
    with h5py.File(root / "afa_masks.h5") as f:
        assert f["masks"].shape == (stats["frames"], H, W) and set(np.unique(f["masks_fine"][:])) <= {0, 1, 2, 3}
        assert set(np.unique(f["masks"][:])) == {0, 1, 2}
    with TouchSim(H, W) as sim:  # the recorded first frame is the world's render of the same layout
        sim.reset(sample_layout("id", WORLD.demo_seed, 0))
        np.testing.assert_array_equal(_hwc_uint8(ds[0]["observation.images.top"]), sim.render("top"))
        np.testing.assert_allclose(ds[0]["observation.state"].numpy(), sim.joints, atol=1e-4)


def test_the_robot_class_closes_the_loop_on_the_world():
    from afa.robots.deploy import run_loop
    from afa.robots.twin import TwinRobot, make_robot

    robot = make_robot("touch", "lighting", 0, 2, height=H, width=W)
    assert isinstance(robot, TwinRobot) and list(robot.action_features) == ["pan.pos", "elbow.pos"]
    state = {}

    def runner(obs):
        assert obs["top"].shape == (H, W, 3)
        state.setdefault("expert", Expert(robot.sim))
        return dict(zip(robot.keys, state["expert"].act().tolist()))

    run_loop(robot, runner, 10, 20, clock=lambda: 0.0, sleep=lambda _s: None)
    assert robot.result["score"] == 1.0 and robot.result["gap_mm"] < 5 and robot.result["steps"] == 20


@pytest.mark.slow
def test_a_policy_trained_on_the_recording_rolls_out_into_the_table(recording, tmp_path):
    import pandas as pd

    from afa.policy.train import TrainConfig
    from afa.robots.source import RealDataset
    from afa.robots.twin_eval import evaluate_twin
    from afa.robots.twin_table import twin_table
    root, _ = recording
    ds = RealDataset.from_dict({"name": WORLD.dataset, "root": str(root), "camera": "observation.images.top",
                                "fps": 10, "masks": True, "train_episodes": [0, 1], "test_episodes": []})
    cfg = TrainConfig(steps=10, batch_size=8, lr=3e-3, warmup_steps=2, hidden=(16,), eval_every=10, device="cpu")
    _, trained = _robots_conftest().import_features_train(ds, tmp_path, "random_vit_t16", cfg)
    csvs = []
    for pooling, (path,) in trained.items():
        csvs.append(tmp_path / f"{pooling}.csv")
        evaluate_twin("touch", [path], ["id", "ood"], 2, 4, csvs[-1], strip_dir=tmp_path / pooling, height=H, width=W)
    df = pd.read_csv(csvs[0])
    assert list(df.columns) == list(WORLD.columns) and len(df) == 4 and (df["steps"] == 4).all()
    assert (tmp_path / "global" / "ood.png").is_file()
    table = twin_table("touch", csvs, tmp_path / "t.md", tmp_path / "t.csv", reps=100)
    assert len(table) == 4 and set(table["n_rollouts"]) == {2}
    assert (tmp_path / "t.md").read_text().startswith("Touching a box")
