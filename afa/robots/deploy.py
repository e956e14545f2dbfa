"""Run a trained policy on a real arm through LeRobot's robot API: ``python -m afa.robots.deploy``.

    camera frame -> frozen PVR -> pooling -> policy (mean action) -> limits -> robot.send_action

at the frame rate of the dataset the policy was trained on. The checkpoint of a policy trained on an
imported LeRobot dataset holds everything needed (``config["lerobot"]``: camera key, state and action
names, fps; the action normalisation): the PVR is rebuilt from the registry and checked against the
features the policy was trained on.

Safety: ``--dry-run`` reads observations and prints the actions without sending any; every action is
clipped to the training actions' range per joint (``--margin`` widens it by a fraction of the range) and,
with ``--max-step``, to within that many units of the joint's present position; Ctrl-C stops at once
(nothing more is sent) and disconnects the robot, which for the SO-101 disables the motors' torque.

Example (SO-101 with one OpenCV camera named like the dataset's ``observation.images.front``)::

    python -m afa.robots.deploy --policy results/policies/dinov3/afa/pick_place/seed0/policy.pt \\
        --port /dev/ttyACM0 --camera-index 0 --dry-run

The same loop drives the simulated SO-101 (``afa.robots.twin``; simulated time, no pacing)::

    python -m afa.robots.deploy --robot twin --policy results/policies/efficientnet_lite0/afa/so101_twin/seed0/policy.pt \\
        --domain ood --rollout 3
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

__all__ = ["PolicyRunner", "run_loop", "make_so101", "main"]

log = logging.getLogger("afa.robots.deploy")
IMAGES_PREFIX = "observation.images."
#: ``--robot`` values that are simulated tabletop twins (``afa.sim.tabletop`` world names).
SIM_ROBOTS = ("twin", "kuka")


def camera_name(camera_key: str) -> str:
    """The robot's camera name of a dataset camera key (``observation.images.front`` -> ``front``)."""
    return camera_key[len(IMAGES_PREFIX):] if camera_key.startswith(IMAGES_PREFIX) else camera_key


@dataclass
class PolicyRunner:
    """One control step: a robot observation dict in, a robot action dict out.

    Build with ``PolicyRunner.load(policy_path)``. ``low``/``high`` are the per-joint action limits.
    ``cameras``: the robot's cameras the policy sees; several are placed side by side in this order, as the
    importer placed them in training (``afa.pvr.views``).
    """

    policy: Any
    pvr: Any
    cameras: tuple[str, ...]
    state_names: list[str]
    action_names: list[str]
    fps: int
    low: torch.Tensor
    high: torch.Tensor
    max_step: float | None = None

    @classmethod
    def load(cls, policy_path: str, weights_dir: str = "resources/weights", device: str = "cpu",
             margin: float = 0.0, max_step: float | None = None) -> PolicyRunner:
        from afa.policy import check_features_match, load_policy
        from afa.pvr import create_pvr, with_views

        policy, cfg = load_policy(policy_path, map_location=device)
        rec = cfg.get("lerobot")
        if not rec:
            raise ValueError(f"{policy_path} was not trained on a LeRobot dataset (its config has no 'lerobot' "
                             "record); deploy policies trained through real_datasets")
        if not policy.has_action_norm:
            raise ValueError(f"{policy_path} has no action normalisation; its actions are not joint targets")
        if margin < 0 or (max_step is not None and not max_step > 0):
            raise ValueError(f"margin must be >= 0 and max_step > 0, got {margin} and {max_step}")
        fa = cfg.get("features_attrs", {})
        cameras = rec.get("cameras") or [rec["camera"]]
        pvr = with_views(create_pvr(cfg["pvr"], weights_dir=weights_dir, device=device,
                                    pretrained=not fa.get("random_init")), len(cameras))  # fmt: skip
        check_features_match(cfg, pvr.name, pvr.embed_dim, pvr.grid if cfg.get("grid") else None,
                             pvr.random_init, pvr.weights_sha256)
        if policy.action_relative:  # the norm is of offsets from the state: clamp to the targets' own range
            lo, hi = (torch.tensor(cfg["action_bounds"][k], dtype=torch.float32) for k in ("low", "high"))
            center, half = (hi + lo) / 2, (hi - lo) / 2
        else:
            center, half = policy.action_center, policy.action_scale
        low = center - (1 + margin) * half
        high = center + (1 + margin) * half
        return cls(policy, pvr, tuple(camera_name(c) for c in cameras), list(rec["state_names"]),
                   list(rec["action_names"]), int(rec["fps"]), low.cpu(), high.cpu(), max_step)

    def check_robot(self, robot: Any) -> None:
        """Raise before moving if the robot's observation/action features lack what the policy uses."""
        obs, act = dict(robot.observation_features), dict(robot.action_features)
        missing = [k for k in (*self.cameras, *self.state_names) if k not in obs]
        if missing:
            raise ValueError(f"the robot observes {sorted(obs)}; the policy needs {missing} as well (name the "
                             f"cameras {list(self.cameras)} in the robot's config)")
        missing = [k for k in self.action_names if k not in act]
        if missing:
            raise ValueError(f"the robot takes actions {sorted(act)}; the policy sends {missing}")

    @torch.no_grad()
    def __call__(self, obs: Mapping[str, Any]) -> dict[str, float]:
        views = [np.asarray(obs[c]) for c in self.cameras]
        for c, v in zip(self.cameras, views):
            if v.dtype != np.uint8 or v.ndim != 3 or v.shape[-1] != 3 or v.shape != views[0].shape:
                raise ValueError(f"camera {c!r} gave {v.dtype} {v.shape}; expected uint8 (H, W, 3), every camera "
                                 f"the size of {self.cameras[0]!r} ({views[0].shape})")
        image = views[0] if len(views) == 1 else np.concatenate(views, axis=1)  # side by side, as imported
        state = torch.tensor([[float(obs[k]) for k in self.state_names]], dtype=torch.float32)
        out = self.pvr.encode(torch.from_numpy(np.ascontiguousarray(image))[None])
        tokens = out.tokens if self.policy.pooling.uses_tokens else None
        action = self.policy.act(tokens, out.global_feat, state.to(out.global_feat.device), deterministic=True)
        action = action.cpu()[0].clamp(self.low, self.high)
        if self.max_step is not None:
            present = torch.tensor([float(obs.get(k, np.nan)) for k in self.action_names])
            ok = torch.isfinite(present)
            action[ok] = torch.minimum(torch.maximum(action[ok], present[ok] - self.max_step), present[ok] + self.max_step)
        return {k: float(v) for k, v in zip(self.action_names, action.tolist())}


def run_loop(robot: Any, runner: Callable[[Mapping[str, Any]], dict[str, float]], fps: int, max_steps: int | None,
             dry_run: bool = False, clock: Callable[[], float] = time.perf_counter,
             sleep: Callable[[float], None] = time.sleep, echo: Callable[[str], None] = print) -> list[dict[str, float]]:
    """get_observation -> runner -> send_action (or print, in a dry run), paced at ``fps``.

    Stops after ``max_steps`` (None: until Ctrl-C). Ctrl-C (KeyboardInterrupt) ends the loop at once
    without sending the step's action; the robot is disconnected in every case (the SO-101's
    ``disconnect`` disables torque). Returns the actions computed.
    """
    if fps < 1:
        raise ValueError(f"fps must be >= 1, got {fps}")
    period = 1.0 / fps
    actions: list[dict[str, float]] = []
    late = 0
    try:
        if not robot.is_connected:
            robot.connect()
        step = 0
        while max_steps is None or step < max_steps:
            t0 = clock()
            action = runner(robot.get_observation())
            if dry_run:
                echo(f"step {step}: " + " ".join(f"{k}={v:.3f}" for k, v in action.items()))
            else:
                robot.send_action(action)
            actions.append(action)
            step += 1
            left = period - (clock() - t0)
            if left > 0:
                sleep(left)
            elif late == 0 or late % 100 == 0:
                late += 1
                log.warning("step %d took %.0f ms, longer than the %.0f ms period at %d fps", step,
                            1e3 * (period - left), 1e3 * period, fps)
    except KeyboardInterrupt:
        echo(f"stopped by Ctrl-C after {len(actions)} steps")
    finally:
        if robot.is_connected:
            robot.disconnect()
    return actions


def make_so101(port: str, cameras: Mapping[str, int | str], width: int | None, height: int | None,
               fps: int, robot_id: str = "afa_so101") -> Any:
    """An SO-101 follower with OpenCV cameras (name -> index or path), through LeRobot's ``make_robot_from_config``."""
    from lerobot.cameras.opencv.configuration_opencv import OpenCVCameraConfig
    from lerobot.robots import make_robot_from_config
    from lerobot.robots.so_follower import SO101FollowerConfig

    cams = {name: OpenCVCameraConfig(index_or_path=i, fps=fps, width=width, height=height) for name, i in cameras.items()}
    try:
        return make_robot_from_config(SO101FollowerConfig(port=port, id=robot_id, cameras=cams))
    except ImportError as err:  # the motor bus SDK is an extra of LeRobot, not needed by the pipeline
        raise ImportError(f"{err}\nThe SO-101 driver needs LeRobot's feetech extra on the machine wired to the "
                          'arm: pip install "lerobot[feetech]==0.6.1"') from err


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m afa.robots.deploy", description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", required=True, help="policy.pt trained on an imported LeRobot dataset")
    p.add_argument("--robot", choices=("so101", *SIM_ROBOTS), default="so101",
                   help="so101: the follower on --port; twin: the simulated SO-101; kuka: the simulated KUKA iiwa 14 "
                   "pushing twin (both afa.robots.twin)")
    p.add_argument("--port", default=None, help="serial port of the SO-101 follower, e.g. /dev/ttyACM0")
    p.add_argument("--robot-id", default="afa_so101", help="LeRobot calibration id of the arm")
    p.add_argument("--camera-index", default="0",
                   help="OpenCV index or device path of the policy's camera (comma-separated, one per camera)")
    p.add_argument("--width", type=int, default=None)
    p.add_argument("--height", type=int, default=None)
    p.add_argument("--domain", default="id", help="twin: scene domain (id, distractors, lighting, ood)")
    p.add_argument("--seed", type=int, default=0, help="twin: scene seed")
    p.add_argument("--rollout", type=int, default=0, help="twin: scene rollout index")
    p.add_argument("--steps", type=int, default=None,
                   help="stop after this many steps (default: Ctrl-C; twin: 60; kuka: 150)")
    p.add_argument("--dry-run", action="store_true", help="print actions, never send them")
    p.add_argument("--margin", type=float, default=0.0, help="widen the training action range by this fraction")
    p.add_argument("--max-step", type=float, default=None, help="largest move per step from the present position")
    p.add_argument("--weights-dir", default="resources/weights")
    p.add_argument("--device", default="cpu")
    return p


def main(argv: list[str] | None = None) -> None:
    a = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    runner = PolicyRunner.load(a.policy, a.weights_dir, a.device, a.margin, a.max_step)
    if a.robot in SIM_ROBOTS:  # a tabletop twin (afa.sim.tabletop): simulated time, no pacing
        from afa.robots.twin import make_robot

        size = {k: v for k, v in (("height", a.height), ("width", a.width)) if v}
        robot = make_robot(a.robot, a.domain, a.seed, a.rollout, cameras=runner.cameras, **size)
        steps, pace = a.steps or robot.world.max_steps, {"sleep": lambda _s: None, "clock": lambda: 0.0}
    else:
        if not a.port:
            raise SystemExit("--port is required with --robot so101 (the follower's serial port)")
        indices = [int(i) if i.isdigit() else i for i in a.camera_index.split(",")]
        if len(indices) != len(runner.cameras):
            raise SystemExit(f"the policy sees cameras {list(runner.cameras)}: give one --camera-index each, "
                             "comma-separated in that order")
        robot = make_so101(a.port, dict(zip(runner.cameras, indices)), a.width, a.height, runner.fps, a.robot_id)
        steps, pace = a.steps, {}
    runner.check_robot(robot)
    log.info("running %s on %s at %d fps%s", a.policy, a.robot, runner.fps, " (dry run)" if a.dry_run else "")
    run_loop(robot, runner, runner.fps, steps, dry_run=a.dry_run, **pace)
    if a.robot in SIM_ROBOTS and robot.result is not None:
        print(f"{a.robot} {a.domain} seed {a.seed} rollout {a.rollout}: {robot.result}")


if __name__ == "__main__":
    main()
