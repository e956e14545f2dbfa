"""How far a video codec moves a frozen PVR's features of the twin's frames, against a change of layout.

    MUJOCO_GL=egl python -m afa.robots.codec_gap [--pvr efficientnet_lite0] [--layouts 20] [--size 224]
        [--sensor-noise 0]

A twin policy trains on the frames of its recorded LeRobot dataset and is deployed on the frames the twin
renders. With lerobot-record's default (AV1, yuv420p, crf 30) the training frames are the decoded video, so
the two differ by the codec. This prints, for the first frames of ``--layouts`` demonstration layouts, the
mean relative L2 distance (``relative_distance``) between the PVR's features of the rendered frame and of the
same frame after each transformation, beside the distance between the features of consecutive layouts (what
the policy has to tell apart) and the pixels' PSNR. One process; no timing.
"""

from __future__ import annotations

import argparse
import io
from typing import Any

import numpy as np

from afa.core.sched import keep_scheduling

__all__ = ["CODECS", "roundtrip", "relative_distance", "gap_table"]

# name -> (codec, pixel format, options); the first is what record_demos writes with video=True
CODECS: dict[str, tuple[str, str, dict[str, str]]] = {
    "AV1 crf 30 yuv420p (lerobot-record's default; twin.video true)": ("libsvtav1", "yuv420p",
                                                                       {"crf": "30", "preset": "8", "g": "2"}),
    "AV1 crf 10 yuv420p": ("libsvtav1", "yuv420p", {"crf": "10", "preset": "8", "g": "2"}),
    "H.264 crf 0 yuv444p (lossless in YUV)": ("libx264", "yuv444p", {"crf": "0", "g": "2"}),
    "H.264 crf 0 rgb24 (lossless)": ("libx264rgb", "rgb24", {"crf": "0", "g": "2"}),
}


def roundtrip(frames: np.ndarray, codec: str, pix_fmt: str, options: dict[str, str], fps: int = 10) -> np.ndarray:
    """uint8 (N, H, W, 3) frames encoded as one video in memory with PyAV (LeRobot's backend) and decoded."""
    import av

    n, h, w, _ = frames.shape
    buf = io.BytesIO()
    with keep_scheduling(), av.open(buf, "w", format="mp4") as out:  # SVT-AV1 as root: afa.core.sched
        stream = out.add_stream(codec, fps, options=options)
        stream.pix_fmt, stream.width, stream.height = pix_fmt, w, h
        for f in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(f), format="rgb24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    buf.seek(0)
    with av.open(buf) as inp:
        dec = np.stack([fr.to_ndarray(format="rgb24") for fr in inp.decode(video=0)])
    if dec.shape != frames.shape:
        raise RuntimeError(f"{codec}: decoded {dec.shape}, encoded {frames.shape}")
    return dec


def relative_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Mean over rows of ||a_i - b_i|| / ||b_i|| (rows flattened)."""
    a = a.reshape(len(a), -1).astype(np.float64)
    b = b.reshape(len(b), -1).astype(np.float64)
    return float(np.mean(np.linalg.norm(a - b, axis=1) / np.linalg.norm(b, axis=1)))


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2))
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)


def _first_frames(n: int, size: int) -> np.ndarray:
    from afa.sim import ensure_gl_backend

    ensure_gl_backend()  # before mujoco is imported: the GL backend and the job's EGL device, or a clear error
    from afa.sim.so101 import DEMO_SEED, TwinSim, sample_layout

    sim = TwinSim(size, size)
    frames = []
    for r in range(n):
        sim.reset(sample_layout("id", DEMO_SEED, r))
        frames.append(sim.render("top"))
    sim.close()
    return np.stack(frames)


def gap_table(pvr_name: str = "efficientnet_lite0", n: int = 20, size: int = 224,
              weights_dir: str = "resources/weights", sensor_noise: float = 0.0) -> list[dict[str, Any]]:
    """One row per transformation: name, psnr, the features' distance to the rendered frame's (global, tokens).

    ``sensor_noise`` > 0: the "rendered" frames get Gaussian noise of that standard deviation (grey levels,
    seeded, rounded), a camera's read noise, before anything else.
    """
    import torch

    from afa.pvr import create_pvr

    pvr = create_pvr(pvr_name, weights_dir=weights_dir, device="cpu")

    def feats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = pvr.encode(torch.from_numpy(np.ascontiguousarray(x)))
        return out.global_feat.numpy(), out.tokens.numpy()

    rng = np.random.default_rng(0)
    live = _first_frames(n, size)
    if sensor_noise > 0:
        live = np.clip(np.rint(live + rng.normal(0.0, sensor_noise, live.shape)), 0, 255).astype(np.uint8)
    g0, t0 = feats(live)
    noise = rng.integers(-1, 2, live.shape)
    variants = {name: roundtrip(live, *spec) for name, spec in CODECS.items()}
    variants["uniform noise of +-1 grey level"] = np.clip(live + noise, 0, 255).astype(np.uint8)
    rows = [{"frames": "the next layout's rendered frame (what the policy must tell apart)",
             "psnr": _psnr(live[1:], live[:-1]), "global": relative_distance(g0[1:], g0[:-1]),
             "tokens": relative_distance(t0[1:], t0[:-1])}]
    for name, x in variants.items():
        g, t = feats(x)
        rows.append({"frames": name, "psnr": _psnr(x, live), "global": relative_distance(g, g0),
                     "tokens": relative_distance(t, t0)})
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m afa.robots.codec_gap", description=__doc__.split("\n\n")[0])
    p.add_argument("--pvr", default="efficientnet_lite0")
    p.add_argument("--layouts", type=int, default=20)
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--weights-dir", default="resources/weights")
    p.add_argument("--sensor-noise", type=float, default=0.0, help="Gaussian read noise on the rendered frames")
    a = p.parse_args(argv)
    rows = gap_table(a.pvr, a.layouts, a.size, a.weights_dir, a.sensor_noise)
    print(f"{a.pvr}, top camera, first frames of {a.layouts} demonstration layouts at {a.size} px, "
          f"sensor noise {a.sensor_noise:g} grey levels")
    print("| frames | PSNR (dB) | global feature distance | token distance |\n|---|---|---|---|")
    for r in rows:
        print(f"| {r['frames']} | {r['psnr']:.1f} | {r['global']:.3f} | {r['tokens']:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
