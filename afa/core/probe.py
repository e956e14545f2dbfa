"""Linear probes: how well a frozen input predicts a quantity, cross-validated by group (e.g. demonstration).

``grouped_folds(groups, k)`` splits whole groups into ``k`` folds (frames of one demonstration never sit on
both sides of a split: neighbouring frames of an episode are near copies). ``ridge_probe(X, Y, groups)``
standardises the inputs on each training fold, picks the ridge penalty by an inner grouped cross-validation
on that fold only, and returns the out-of-fold predictions: the error of those is what the input carries
about ``Y`` beyond chance, with nothing of the held-out fold used to fit or to choose.

The ridge solution is computed in the dual (kernel) form ``W = X^T (X X^T + lam I)^-1 Y`` through one
eigendecomposition of the Gram matrix per fold, so that wide inputs (a PVR's flattened tokens: 49 x 1280
values) cost O(n^2 p) and every penalty of the grid is free once the decomposition is done.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["grouped_folds", "ridge_fit_predict", "ridge_probe", "LAMBDAS"]

#: The ridge penalties searched (relative to the number of standardised input columns' scale: see ridge_probe).
LAMBDAS: tuple[float, ...] = (1e-2, 1e-1, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5)


def grouped_folds(groups: np.ndarray, k: int) -> list[np.ndarray]:
    """Boolean test masks of ``k`` folds holding whole groups, groups dealt round-robin in sorted order.

    Raises ValueError when there are fewer than ``k`` groups (or k < 2).
    """
    groups = np.asarray(groups)
    uniq = np.unique(groups)
    if k < 2 or len(uniq) < k:
        raise ValueError(f"grouped_folds: need k >= 2 and at least k groups, got k={k} and {len(uniq)} groups")
    fold_of = {g: i % k for i, g in enumerate(uniq)}
    f = np.array([fold_of[g] for g in groups])
    return [f == i for i in range(k)]


def _standardise(train: np.ndarray, *others: np.ndarray) -> list[np.ndarray]:
    mu = train.mean(0)
    sd = train.std(0)
    sd = np.where(sd > 1e-8, sd, 1.0)
    return [(a - mu) / sd for a in (train, *others)]


def ridge_fit_predict(X: np.ndarray, Y: np.ndarray, X_new: np.ndarray, lambdas: Sequence[float]) -> np.ndarray:
    """Predictions (len(lambdas), n_new, q) of ridge regressions of ``Y`` on ``X`` with an intercept.

    Minimises ||Y - mu - X W||^2 + lam ||W||^2 per penalty (``X`` as given: standardise it first); the dual
    form through one eigendecomposition of the centred Gram matrix.
    """
    X = np.asarray(X, np.float64)
    Y = np.asarray(Y, np.float64)
    X_new = np.asarray(X_new, np.float64)
    xm, ym = X.mean(0), Y.mean(0)
    Xc, Yc = X - xm, Y - ym
    K = Xc @ Xc.T
    evals, evecs = np.linalg.eigh(K)
    evals = np.clip(evals, 0.0, None)
    kx = (X_new - xm) @ Xc.T  # (n_new, n)
    proj = evecs.T @ Yc  # (n, q)
    out = []
    for lam in lambdas:
        alpha = evecs @ (proj / (evals + float(lam))[:, None])  # (K + lam I)^-1 Yc
        out.append(kx @ alpha + ym)
    return np.stack(out)


def ridge_probe(X: np.ndarray, Y: np.ndarray, groups: np.ndarray, k: int = 5, inner_k: int = 4,
                lambdas: Sequence[float] = LAMBDAS) -> tuple[np.ndarray, list[float]]:
    """Out-of-fold predictions of ``Y`` (n, q) from ``X`` (n, p), grouped ``k``-fold; returns (pred, chosen).

    Each outer training fold is standardised on itself; the penalty (scaled by the input width p, so a grid
    fits both a 5-column and a 60,000-column input) minimising the summed squared error of an inner grouped
    ``inner_k``-fold split of that training fold (fewer folds if it holds fewer groups) is used for its test
    fold. ``chosen``: that penalty per fold. Needs at least ``k`` groups, and 2 in every training fold.
    """
    X = np.asarray(X, np.float64).reshape(len(X), -1)
    Y = np.asarray(Y, np.float64).reshape(len(Y), -1)
    groups = np.asarray(groups)
    if not len(X) == len(Y) == len(groups):
        raise ValueError(f"ridge_probe: X, Y and groups need the same length, got {len(X)}, {len(Y)}, {len(groups)}")
    lams = [float(v) * X.shape[1] for v in lambdas]
    pred = np.zeros_like(Y)
    chosen = []
    for test in grouped_folds(groups, k):
        tr = ~test
        Xtr, Xte = _standardise(X[tr], X[test])
        err = np.zeros(len(lams))
        for inner in grouped_folds(groups[tr], min(inner_k, len(np.unique(groups[tr])))):
            a, b = _standardise(Xtr[~inner], Xtr[inner])
            p = ridge_fit_predict(a, Y[tr][~inner], b, lams)
            err += ((p - Y[tr][inner]) ** 2).sum(axis=(1, 2))
        best = int(np.argmin(err))
        chosen.append(lams[best] / X.shape[1])
        pred[test] = ridge_fit_predict(Xtr, Y[tr], Xte, [lams[best]])[0]
    return pred, chosen
