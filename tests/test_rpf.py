"""The particle filter against problems whose posterior is known exactly.

Monte-Carlo bounds: a weighted cloud with effective sample size ``N_eff`` estimates a mean with
standard error ``sd / sqrt(N_eff)``; the tests allow 4.5 standard errors (a chance failure
below 1e-5 per check). A variance is checked to ``4.5 sqrt(2 / N_eff)`` relative. The Kolmogorov-
Smirnov distance is checked against the 0.1% critical value ``1.95 / sqrt(N_eff)``, with
``N_eff`` counted over distinct particles (a rejected MCMC move leaves copies).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from robcal.estimators.rpf import (
    effective_sample_size,
    kernel_draws,
    normalized_weights,
    optimal_bandwidth,
    particle_filter,
    regularize,
    systematic_resample,
    weighted_mean_cov,
)


def test_systematic_resampling_counts() -> None:
    rng = np.random.default_rng(0)
    w = rng.random(1000)
    w /= w.sum()
    counts = np.bincount(systematic_resample(w, rng), minlength=1000)
    assert counts.sum() == 1000
    assert np.all(counts >= np.floor(1000 * w) - 1e-9) and np.all(counts <= np.ceil(1000 * w))


def test_weights_and_ess() -> None:
    assert effective_sample_size(normalized_weights(np.zeros(50))) == pytest.approx(50)
    lw = np.full(50, -np.inf)
    lw[3] = -1e5  # extreme log-weights stay finite after normalization
    w = normalized_weights(lw)
    assert w[3] == 1.0 and effective_sample_size(w) == pytest.approx(1.0)


def test_optimal_bandwidth_formula() -> None:
    assert optimal_bandwidth(1, 1000) == pytest.approx((4 / 3) ** 0.2 * 1000**-0.2)
    c2 = math.pi  # area of the unit disc
    expected = (8 * 6 * (2 * math.sqrt(math.pi)) ** 2 / c2) ** (1 / 6) * 500 ** (-1 / 6)
    assert optimal_bandwidth(2, 500, "epanechnikov") == pytest.approx(expected)


@pytest.mark.parametrize(("kernel", "var"), [("gaussian", 1.0), ("epanechnikov", 1 / 7)])
def test_kernel_draws(kernel: str, var: float) -> None:
    e = kernel_draws(kernel, 200_000, 3, np.random.default_rng(2))
    assert np.abs(e.mean(axis=0)).max() < 0.01
    np.testing.assert_allclose(e.var(axis=0), var, rtol=0.02)
    if kernel == "epanechnikov":
        assert np.linalg.norm(e, axis=1).max() <= 1.0


def test_kernel_draws_come_from_the_generator() -> None:
    a = kernel_draws("gaussian", 10, 2, np.random.default_rng(7))
    b = np.random.default_rng(7).standard_normal((10, 2))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("shrink", [True, False])
def test_regularization_moments(shrink: bool) -> None:
    rng = np.random.default_rng(3)
    N, h = 40_000, 0.42
    X = rng.multivariate_normal([1.0, -2.0], [[2.0, 0.6], [0.6, 0.5]], N)
    w = normalized_weights(rng.normal(0, 0.3, N))
    mean0, cov0 = weighted_mean_cov(X, w)
    Y = regularize(X, w, h, "gaussian", rng, shrink=shrink)
    mean1, cov1 = weighted_mean_cov(Y, np.full(N, 1 / N))
    # The new mean differs from the old by resampling noise (at most var/N for systematic
    # resampling) plus kernel noise (h^2 var/N): together at most (2 + h^2) var/N, 1.5^2 var/N.
    se = np.sqrt((2 + h * h) * np.diag(cov0) / N)
    assert np.all(np.abs(mean1 - mean0) < 4.5 * se)
    expected = cov0 if shrink else (1 + h * h) * cov0
    # A variance from N draws has relative error sqrt(2/N); resampling duplicates about halve the
    # independent draws, hence sqrt(2 * 2 / N).
    np.testing.assert_allclose(np.diag(cov1), np.diag(expected), rtol=4.5 * np.sqrt(4 / N))


def _linear_gaussian(seed: int):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    H = rng.normal(size=(20, 2))
    x_true = np.array([0.7, -0.4])
    R = 0.25
    y = H @ x_true + rng.normal(0, math.sqrt(R), 20)
    P0 = np.diag([1.0, 2.0])
    cov = np.linalg.inv(np.linalg.inv(P0) + H.T @ H / R)
    mean = cov @ (H.T @ y / R)
    return H, y, R, P0, mean, cov


def test_rpf_matches_the_linear_gaussian_posterior() -> None:
    H, y, R, P0, mean, cov = _linear_gaussian(4)
    rng = np.random.default_rng(5)
    N = 20_000
    out = particle_filter(
        lambda k, X: -0.5 * (y[k] - X @ H[k]) ** 2 / R,
        20,
        rng.multivariate_normal(np.zeros(2), P0, N),
        rng,
        bandwidth="optimal",
        shrink=True,
        max_iterations=20,  # each measurement once: the Bayesian posterior
    )
    assert out.resamples > 0  # the test exercises regularization, not plain importance sampling
    n_eff = effective_sample_size(out.weights)
    se = np.sqrt(np.diag(cov) / n_eff)
    assert np.all(np.abs(out.mean - mean) < 4.5 * se), (out.mean, mean, se)
    np.testing.assert_allclose(np.diag(out.covariance), np.diag(cov),
                               rtol=4.5 * np.sqrt(2 / n_eff))  # fmt: skip


def _bimodal(seed: int, n: int, move: bool) -> tuple[float, float, float]:
    """y_k = x^2 + e_k: a posterior with modes at about +-1. Returns the Kolmogorov-Smirnov
    distance of the weighted cloud to the exact posterior, the effective number of distinct
    particles and the weight on x > 0."""
    rng = np.random.default_rng(seed)
    sigma, prior_sd = 0.3, 1.5
    y = 1.0 + rng.normal(0, sigma, 8)
    grid = np.linspace(-4, 4, 40_001)
    misfit = np.sum((y[:, None] - grid[None] ** 2) ** 2, axis=0)
    log_post = -0.5 * (grid / prior_sd) ** 2 - 0.5 * misfit / sigma**2
    cdf = np.cumsum(np.exp(log_post - log_post.max()))
    cdf /= cdf[-1]
    out = particle_filter(
        lambda k, X: -0.5 * (y[k] - X[:, 0] ** 2) ** 2 / sigma**2,
        8,
        rng.normal(0, prior_sd, (n, 1)),
        rng,
        bandwidth="optimal",
        max_iterations=8,  # each measurement once: the Bayesian posterior
        move=move,
        log_prior=lambda X: -0.5 * (X[:, 0] / prior_sd) ** 2,
    )
    assert out.resamples > 0  # regularization is exercised
    x = out.particles[:, 0]
    order = np.argsort(x)
    ks = float(np.max(np.abs(np.cumsum(out.weights[order]) - np.interp(x[order], grid, cdf))))
    _, inverse = np.unique(x, return_inverse=True)  # a rejected move leaves duplicates
    n_eff = effective_sample_size(np.bincount(inverse, weights=out.weights))
    return ks, n_eff, float(out.weights[x > 0].sum())


@pytest.mark.parametrize("seed", range(5))
def test_rpf_with_mcmc_move_matches_a_bimodal_posterior(seed: int) -> None:
    ks, n_eff, right = _bimodal(seed, 20_000, move=True)
    assert ks < 1.95 / math.sqrt(n_eff), (ks, n_eff)  # KS test at the 0.1% level
    assert right == pytest.approx(0.5, abs=4.5 * 0.5 / math.sqrt(n_eff))


def test_plain_rpf_keeps_both_modes_of_a_bimodal_posterior() -> None:
    """The seed's RPF (no move step) whitens its kernel by the global covariance, which spans
    both modes, so its cloud is not asserted to match the exact posterior (see the move step
    above); it must keep the weight of the two symmetric modes equal, though."""
    runs = [_bimodal(seed, 20_000, move=False) for seed in range(5)]
    assert all(right == pytest.approx(0.5, abs=0.05) for _, _, right in runs)


def test_rpf_with_move_respects_bounded_noise() -> None:
    """y_k = x + u_k, u uniform in +-0.5: the posterior is the prior cut to an interval."""
    rng = np.random.default_rng(10)
    a = 0.5
    y = 0.3 + rng.uniform(-a, a, 6)
    lo, hi = y.max() - a, y.min() + a
    exact = stats.truncnorm(lo, hi)
    out = particle_filter(
        lambda k, X: np.where(np.abs(y[k] - X[:, 0]) <= a, 0.0, -np.inf),
        6,
        rng.normal(0, 1, (20_000, 1)),
        rng,
        bandwidth="optimal",
        max_iterations=6,
        move=True,
        log_prior=lambda X: -0.5 * X[:, 0] ** 2,
    )
    x = out.particles[out.weights > 0, 0]
    assert x.min() >= lo and x.max() <= hi  # nothing outside what the data allow
    _, inverse = np.unique(out.particles[:, 0], return_inverse=True)
    n_eff = effective_sample_size(np.bincount(inverse, weights=out.weights))
    mean = float(out.weights @ out.particles[:, 0])
    assert abs(mean - exact.mean()) < 4.5 * exact.std() / math.sqrt(n_eff)


def test_zero_likelihood_everywhere_is_an_error() -> None:
    rng = np.random.default_rng(9)
    with pytest.raises(Exception, match="zero likelihood"):
        particle_filter(lambda k, X: np.full(X.shape[0], -np.inf), 3, rng.normal(size=(10, 1)),
                        rng)  # fmt: skip
