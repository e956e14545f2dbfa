"""The codec-gap measurement (afa.robots.codec_gap): its distance against an independent formula, the
lossless codec exact and the recorded one not, and the table on a few real twin frames."""

from __future__ import annotations

import numpy as np
import pytest

from afa.robots.codec_gap import CODECS, gap_table, relative_distance, roundtrip


def test_relative_distance_matches_a_loop():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(5, 4, 3)), rng.normal(size=(5, 4, 3))
    ref = np.mean([np.sqrt(((a[i] - b[i]) ** 2).sum()) / np.sqrt((b[i] ** 2).sum()) for i in range(5)])
    assert relative_distance(a, b) == pytest.approx(ref, rel=1e-12)
    assert relative_distance(b, b) == 0.0


def test_lossless_roundtrip_is_exact_and_the_recorded_codec_is_not():
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:32, 0:48]
    base = np.stack([xx * 5, yy * 7, (xx + yy) * 3], -1) % 256
    frames = np.stack([np.clip(base + rng.integers(-20, 21, base.shape), 0, 255) for _ in range(4)]).astype(np.uint8)
    lossless = roundtrip(frames, *CODECS["H.264 crf 0 rgb24 (lossless)"])
    np.testing.assert_array_equal(lossless, frames)
    recorded = roundtrip(frames, *next(iter(CODECS.values())))
    assert recorded.shape == frames.shape and recorded.dtype == np.uint8
    assert not np.array_equal(recorded, frames)
    assert np.abs(recorded.astype(int) - frames).mean() < 20  # a lossy copy, not garbage


def test_gap_table_on_twin_frames():
    rows = {r["frames"]: r for r in gap_table("random_vit_t16", n=3, size=48)}
    assert rows["H.264 crf 0 rgb24 (lossless)"]["global"] == 0.0
    assert rows["H.264 crf 0 rgb24 (lossless)"]["psnr"] == float("inf")
    recorded = rows[next(iter(CODECS))]
    assert recorded["global"] > 0 and recorded["tokens"] > 0 and 20 < recorded["psnr"] < 60
    assert len(rows) == len(CODECS) + 2
    noisy = {r["frames"]: r for r in gap_table("random_vit_t16", n=3, size=48, sensor_noise=2.0)}
    assert noisy["H.264 crf 0 rgb24 (lossless)"]["global"] == 0.0
    assert noisy[next(iter(CODECS))]["global"] != recorded["global"]  # the noise reached the frames
