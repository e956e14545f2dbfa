"""Distractors: purely visual, clear of the task, labelled scene, with a mask of their own."""

import numpy as np
import pytest

from afa.sim.metaworld import EnvConfig, VisuomotorEnv
from afa.sim.metaworld.distractors import CLEARANCE, COUNT_RANGE, HALF_SIZE_RANGE, SHAPES, TABLE_TOP
from afa.sim.metaworld.perturb import sample_scene

pytestmark = pytest.mark.filterwarnings("ignore:Constant")
SIX_TASKS = ["assembly-v3", "bin-picking-v3", "coffee-pull-v3", "peg-insert-side-v3", "pick-place-wall-v3",
             "shelf-place-v3"]  # fmt: skip


def test_sampled_distractors_stay_in_their_ranges():
    seen = set()
    for r in range(100):
        ds = sample_scene("distractors", "box-close-v3", r % 3, r).distractors
        assert COUNT_RANGE[0] <= len(ds) <= COUNT_RANGE[1]
        for d in ds:
            seen.add(d.shape)
            size = np.asarray(d.size)
            assert np.all(size[size > 0] >= HALF_SIZE_RANGE[0]) and np.all(size <= HALF_SIZE_RANGE[1])
            assert all(0 <= c <= 1 for c in d.rgba)
            (x0, x1), (y0, y1), _ = TABLE_TOP
            for x, y in d.candidates:  # the whole footprint lies on the table top
                assert x0 + d.radius <= x <= x1 - d.radius and y0 + d.radius <= y <= y1 - d.radius
    assert seen == set(SHAPES)


def _object_rects(env):
    """World xy rectangles of every task-object and fixture geom now (from MuJoCo's geom bounding boxes)."""
    m, d = env.model, env.data
    out = []
    for g in env._fixture_geoms:  # task objects and fixtures (walls, shelves, receptacles)
        c, s = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        corners = np.array([[a, b, e] for a in (-1, 1) for b in (-1, 1) for e in (-1, 1)]) * s + c
        w = d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T
        out.append((w[:, 0].min(), w[:, 1].min(), w[:, 0].max(), w[:, 1].max()))
    return np.array(out)


def _gap(placed, rects):
    """Smallest distance between a distractor's footprint and a task-object rectangle."""
    x, y = placed.pos[:2]
    dx = np.maximum(np.maximum(rects[:, 0] - x, x - rects[:, 2]), 0)
    dy = np.maximum(np.maximum(rects[:, 1] - y, y - rects[:, 3]), 0)
    return float(np.hypot(dx, dy).min() - placed.distractor.radius)


@pytest.mark.parametrize("task", SIX_TASKS)
def test_distractors_clear_of_task_objects_and_labelled_scene(task):
    with VisuomotorEnv(EnvConfig(task, image_size=64, shadows=False), masks=True) as env:
        for r in range(3):
            scene = sample_scene("distractors", task, 0, r)
            obs = env.reset("eval", r)
            clean_mask = obs.mask
            assert not obs.distractors.any()  # no distractor scene: an empty mask
            env.apply_scene(scene)
            image, mask, dmask = env.render_with_masks()
            assert len(env.distractors) >= 1
            rects = _object_rects(env)
            for p in env.distractors:
                assert _gap(p, rects) >= CLEARANCE - 1e-9
                assert abs(p.pos[2] - p.distractor.half_height - TABLE_TOP[2]) < 1e-12  # resting on the table
            assert dmask.any() and (mask[dmask] == 0).all()  # visible, and labelled "scene"
            assert not (dmask & (clean_mask == 2)).any()  # never in front of a task object
            assert ((mask == 2) == (clean_mask == 2)).all()  # task objects fully visible as before
            # every pixel that changed label from the clean frame is a distractor pixel (or its edge)
            assert (mask != clean_mask).sum() <= dmask.sum()
            env.restore_scene()
            assert not env.render_with_masks()[2].any()


def _expert_run(task, scene, steps, size=32):
    with VisuomotorEnv(EnvConfig(task, image_size=size, shadows=False), masks=True) as env:
        if scene is not None:
            env.apply_scene(scene)
        env.reset("eval", 1)
        actions, qpos, frames, dmasks, solved, gaps = [], [], [], [], False, []
        for _ in range(steps):
            a = env.expert_action()
            obs, ok = env.step(a)
            actions.append(a)
            qpos.append(env.data.qpos.copy())
            frames.append(obs.image)
            dmasks.append(obs.distractors)
            solved = solved or ok
            if env.distractors:  # objects move: they stay clear of the distractors all the way
                rects = _object_rects(env)
                gaps.append(min(_gap(p, rects) for p in env.distractors))
        return np.stack(actions), np.stack(qpos), np.stack(frames), np.stack(dmasks), solved, gaps


@pytest.mark.parametrize("task,steps", [("drawer-open-v3", 120), ("pick-place-wall-v3", 150)])
def test_distractors_do_not_change_the_expert(task, steps):
    scene = sample_scene("distractors", task, 0, 1)
    a0, q0, f0, d0, ok0, _ = _expert_run(task, None, steps)
    a1, q1, f1, d1, ok1, gaps = _expert_run(task, scene, steps)
    np.testing.assert_array_equal(a0, a1)  # same actions ...
    np.testing.assert_array_equal(q0, q1)  # ... and states, bit for bit
    assert ok0 and ok1  # the expert succeeds with and without them
    assert not np.array_equal(f0, f1) and d1.any() and not d0.any()  # while the images do show them
    assert min(gaps) > 0  # a moved object never reaches a distractor's footprint


def test_distractor_objects_have_their_own_ids_in_the_segmentation():
    from afa.sim.metaworld.distractors import distractor_mask

    with VisuomotorEnv(EnvConfig("bin-picking-v3", image_size=96, shadows=False)) as env:
        r = next(r for r in range(20) if len(sample_scene("distractors", "bin-picking-v3", 0, r).distractors) >= 3)
        env.apply_scene(sample_scene("distractors", "bin-picking-v3", 0, r))
        env.reset("eval", 0)
        n = len(env.distractors)
        rr = env.renderer
        rr.update_scene(env.data, camera=env.camera_id, scene_option=env._option)
        from afa.sim.metaworld.distractors import add_to_scene

        add_to_scene(rr.scene, env.distractors)
        rr.enable_segmentation_rendering()
        seg = rr.render()
        rr.disable_segmentation_rendering()
        ids = set(np.unique(seg[..., 0][distractor_mask(seg)]).tolist())
        assert ids == set(range(n))  # each placed distractor is visible and separately identified


def test_placement_picks_the_first_clear_candidate():
    """place_distractors against a brute-force check on a synthetic keep-out (camera looking straight down)."""
    from afa.sim.metaworld.distractors import Distractor, Keepout, place_distractors

    rng = np.random.default_rng(0)
    keep = Keepout(
        boxes=np.array([[-0.1, 0.5, 0.1, 0.7]]),
        segments=np.array([[[0.0, 0.0], [0.0, 0.6]], [[0.0, 0.6], [0.4, 0.9]]]),
        cam_pos=np.array([0.0, 0.6, 2.0]),
        cam_mat=np.eye(3),
        fovy=60.0,
    )
    cands = tuple((float(x), float(y)) for x, y in rng.uniform([-0.6, 0.25], [0.6, 0.95], (200, 2)))
    ds = tuple(Distractor("cylinder", (0.03, 0.02, 0.0), (1, 0, 0, 1), 0.0, cands[k::4]) for k in range(4))

    seg_pts = np.concatenate([np.linspace(a, b, 20001) for a, b in keep.segments])  # dense samples

    def clear(x, y, r, placed):
        bx = keep.boxes[0]
        box_gap = np.hypot(max(bx[0] - x, x - bx[2], 0), max(bx[1] - y, y - bx[3], 0))
        seg_gap = np.hypot(seg_pts[:, 0] - x, seg_pts[:, 1] - y).min()
        # centre (z = 0.02) and top (z = 0.04) within 92% of the half field of view of the camera at z = 2
        in_view = all(abs(v - c) / (2.0 - z) < np.tan(np.deg2rad(30)) * 0.92
                      for v, c in ((x, 0.0), (y, 0.6)) for z in (0.02, 0.04))  # fmt: skip
        apart = all(np.hypot(x - q[0], y - q[1]) >= r + 0.03 + 0.01 for q in placed)
        return box_gap >= r + CLEARANCE and seg_gap >= r + CLEARANCE - 1e-4 and in_view and apart

    placed = place_distractors(ds, keep)
    want, got_pos = [], []
    for d in ds:
        k = next((i for i, (x, y) in enumerate(d.candidates) if clear(x, y, d.radius, got_pos)), None)
        if k is not None:
            want.append(k)
            got_pos.append(d.candidates[k])
    assert [p.candidate for p in placed] == want and len(want) >= 2
    assert place_distractors(ds, keep, unobstructed=lambda p: False) == ()  # hidden candidates are skipped
