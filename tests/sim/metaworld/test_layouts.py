"""Evaluation layouts are a function of (task, seed, rollout): issue 20, finding 5.

The old scheduler reset every seed's rollout ``i`` to ``("eval", i)``, so all seeds met the same in-domain
layouts and the seed bootstrap could not see layout variance (one layout that always failed looked certain).
"""

import numpy as np
import pytest

from afa.sim.metaworld import EnvConfig, VisuomotorEnv, eval_layout_index, layout_seed

pytestmark = pytest.mark.filterwarnings("ignore:Constant")


def test_eval_layout_index_is_injective_and_keeps_seed_zero():
    idx = {eval_layout_index(s, r) for s in range(8) for r in range(50)}
    assert len(idx) == 8 * 50
    assert [eval_layout_index(0, r) for r in range(5)] == [0, 1, 2, 3, 4]  # the analysis frames' layouts
    seeds = {layout_seed("box-close-v3", "eval", eval_layout_index(s, 3)) for s in range(8)}
    assert len(seeds) == 8
    with pytest.raises(ValueError, match="rollout index"):
        eval_layout_index(0, 2**16)
    with pytest.raises(ValueError, match="smaller training seeds"):
        eval_layout_index(2**14, 0)


def _first_layouts(seed: int, n: int = 3) -> list[np.ndarray]:
    """The object layouts the evaluation scheduler gives the first ``n`` in-domain rollouts of ``seed``."""
    from afa.evaluation.lockstep import SlotScheduler

    env = VisuomotorEnv(EnvConfig("drawer-open-v3", image_size=32, shadows=False))
    try:
        jobs = [("id", i) for i in range(n)]
        sched = SlotScheduler([env], jobs, seed, "drawer-open-v3", 5, False, {"reset": 0.0})
        out = []
        for _ in jobs:
            sched.start(sched.slots[0])
            out.append(env.layout.copy())
            sched.finish(sched.slots[0])
        return out
    finally:
        env.close()


def test_in_domain_layouts_differ_between_seeds_and_repeat_within_one():
    a0, a0_again, a1 = _first_layouts(0), _first_layouts(0), _first_layouts(1)
    for x, y in zip(a0, a0_again):  # every pooling of seed 0 (a new scheduler each) meets the same layouts
        np.testing.assert_array_equal(x, y)
    assert all(not np.allclose(x, y) for x, y in zip(a0, a1))  # another seed meets others
