"""A world's expert success rate on random layouts, without rendering: ``python -m afa.sim.so101.record``,
``python -m afa.sim.kuka.record`` (each world's ``record`` module calls :func:`main`)."""

from __future__ import annotations

import argparse
import json

from afa.sim.tabletop.record import expert_success
from afa.sim.tabletop.world import get_world

__all__ = ["main"]


def main(world: str, argv: list[str] | None = None) -> None:
    w = get_world(world)
    p = argparse.ArgumentParser(description=f"The {w.title} expert's success rate")
    p.add_argument("--n", type=int, default=100)
    p.add_argument("--domain", default="id")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--noise-deg", type=float, default=0.0, help="executed-action noise (degrees), as in recording")
    a = p.parse_args(argv)
    print(json.dumps(expert_success(w, a.n, a.domain, a.seed, noise_deg=a.noise_deg)))
