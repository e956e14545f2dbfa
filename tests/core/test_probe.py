"""The linear probe of the twin's ladder against reference formulas and answers known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from afa.core.probe import grouped_folds, ridge_fit_predict, ridge_probe


def test_grouped_folds_keep_every_group_whole_and_cover_each_frame_once():
    groups = np.repeat(np.arange(7), [3, 1, 4, 2, 5, 1, 2])
    folds = grouped_folds(groups, 3)
    assert np.array_equal(np.sum(folds, axis=0), np.ones(len(groups)))
    for f in folds:
        for g in np.unique(groups):
            assert f[groups == g].all() or not f[groups == g].any()
    with pytest.raises(ValueError, match="at least k groups"):
        grouped_folds(np.arange(2), 3)


@pytest.mark.parametrize("p", [3, 40])  # fewer and more columns than rows
def test_dual_ridge_equals_the_primal_normal_equations(p):
    rng = np.random.default_rng(p)
    X, Y, Xn = rng.normal(size=(12, p)), rng.normal(size=(12, 2)), rng.normal(size=(5, p))
    lam = 0.7
    xm, ym = X.mean(0), Y.mean(0)
    W = np.linalg.solve((X - xm).T @ (X - xm) + lam * np.eye(p), (X - xm).T @ (Y - ym))  # primal, reference
    want = (Xn - xm) @ W + ym
    got = ridge_fit_predict(X, Y, Xn, [lam])[0]
    np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-10)


def test_probe_recovers_a_linear_target_and_finds_nothing_in_noise():
    rng = np.random.default_rng(0)
    groups = np.repeat(np.arange(20), 10)
    X = rng.normal(size=(200, 30))
    beta = rng.normal(size=(30, 2))
    Y = X @ beta + 0.01 * rng.normal(size=(200, 2))
    pred, lams = ridge_probe(X, Y, groups)
    assert len(lams) == 5
    assert np.abs(pred - Y).mean() < 0.05 * np.abs(Y - Y.mean(0)).mean()
    # noise inputs: out-of-fold predictions are no better than the mean (within sampling error)
    Z = rng.normal(size=(200, 30))
    pred, _ = ridge_probe(Z, Y, groups)
    base = np.abs(Y - Y.mean(0)).mean()
    assert np.abs(pred - Y).mean() > 0.9 * base


def test_probe_cannot_cheat_through_frames_of_the_same_demonstration():
    """A per-demonstration code identifies the target within a demonstration only: grouped CV sees nothing."""
    rng = np.random.default_rng(1)
    groups = np.repeat(np.arange(15), 8)
    y = rng.normal(size=15)[groups][:, None]  # one value per demonstration
    X = np.eye(15)[groups] + 1e-3 * rng.normal(size=(120, 15))  # one-hot of the demonstration
    pred, _ = ridge_probe(X, y, groups)
    assert np.abs(pred - y).mean() > 0.8 * np.abs(y - y.mean()).mean()
