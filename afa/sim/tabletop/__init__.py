"""The tabletop kit: what every simulated tabletop world shares (docs/design.md, "Tabletop worlds").

``world`` (the ``World`` description and the registry), ``sim`` (the simulator base: reset, step, render,
masks, close), ``layout`` (domains, the key light, placed items, clearance), ``items`` (the 20 everyday
distractors), ``scene`` (MuJoCo helpers: render settings, floor and light, items, applying a layout) and
``record`` (the expert loop with its one settle rule and ``on_step`` hook, and the LeRobot recorder).
A world (``afa.sim.so101``, ``afa.sim.kuka``) keeps only its assets, expert, task layout and score, and
describes itself with a ``World``. ``cli.main`` prints a world's expert success rate.
"""

from afa.sim.tabletop.layout import DOMAINS, Light, PlacedItem
from afa.sim.tabletop.record import STATS_FILE, dataset_features, expert_success, record_demos, run_expert
from afa.sim.tabletop.sim import TabletopSim
from afa.sim.tabletop.world import World, get_world, list_worlds, register_world

__all__ = ["DOMAINS", "Light", "PlacedItem", "STATS_FILE", "dataset_features", "expert_success", "record_demos",
           "run_expert", "TabletopSim", "World", "get_world", "list_worlds", "register_world"]
