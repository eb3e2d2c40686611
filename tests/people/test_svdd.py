"""SVDD with negative examples: KKT conditions, hand-made cases, and scikit-learn's OneClassSVM as a peer."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import spearmanr

from pomona.errors import ModelError
from pomona.people.svdd import SVDD, gaussian_kernel


def blob(rng, n, centre, scale=0.5):
    return rng.normal(size=(n, 2)) * scale + centre


def test_positive_only_ranks_like_one_class_svm():
    """Tax & Duin: with a Gaussian kernel and no negatives, SVDD(C) ≡ ν-OCSVM with ν = 1/(C·n)."""
    from sklearn.svm import OneClassSVM

    rng = np.random.default_rng(0)
    X = blob(rng, 120, [0.0, 0.0])
    sigma, nu = 1.0, 0.1
    svdd = SVDD(c_pos=1.0 / (nu * len(X)), sigma=sigma).fit(X, np.ones(len(X)))
    oc = OneClassSVM(kernel="rbf", gamma=1.0 / sigma**2, nu=nu, tol=1e-10).fit(X)
    Z = rng.uniform(-3, 3, size=(400, 2))
    rho = spearmanr(svdd.decision_function(Z), oc.decision_function(Z)).statistic
    assert rho > 0.999
    agree = np.mean(svdd.predict(Z) == (oc.predict(Z) > 0))
    assert agree > 0.98


def test_kkt_conditions():
    rng = np.random.default_rng(1)
    X = np.vstack((blob(rng, 60, [0, 0]), blob(rng, 30, [1.5, 0], 0.3)))
    y = np.r_[np.ones(60), -np.ones(30)]
    m = SVDD(c_pos=0.1, c_neg=0.2, sigma=1.0).fit(X, y)
    assert m.coef.sum() == pytest.approx(1.0, abs=1e-6)  # Σ y_i α_i = 1
    pos = m.coef > 0
    assert np.all(m.coef[pos] <= 0.1 + 1e-9) and np.all(-m.coef[~pos] <= 0.2 + 1e-9)
    # ‖a‖² recomputed from the support vectors
    K = gaussian_kernel(m.support, m.support, 1.0)
    assert m.centre_norm2 == pytest.approx(float(m.coef @ K @ m.coef))


def test_two_points_wide_kernel_centre_between_them():
    # with σ ≫ spread the kernel is nearly linear: the sphere is centred midway, R reaches both points
    X = np.array([[-1.0, 0.0], [1.0, 0.0]])
    m = SVDD(c_pos=1.0, sigma=50.0).fit(X, np.ones(2))
    d = m.decision_function(np.array([[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [2.0, 0.0]]))
    assert d[0] > 0 and d[3] < 0
    assert abs(d[1]) < 1e-6 and abs(d[2]) < 1e-6


def test_negative_examples_carve_the_boundary():
    rng = np.random.default_rng(2)
    targets = blob(rng, 80, [0, 0], 0.6)
    intruder = np.array([[0.9, 0.0]])
    negatives = intruder + rng.normal(size=(15, 2)) * 0.1
    alone = SVDD(c_pos=0.05, sigma=0.8).fit(targets, np.ones(80))
    assert alone.decision_function(intruder)[0] > 0  # without negatives the intruder is inside
    X = np.vstack((targets, negatives))
    y = np.r_[np.ones(80), -np.ones(15)]
    carved = SVDD(c_pos=0.05, c_neg=1.0, sigma=0.8).fit(X, y)
    assert carved.decision_function(intruder)[0] < 0
    assert carved.predict(np.array([[-0.5, 0.0]]))[0] == 1  # the far side stays a target


def test_save_and_load_give_the_same_decisions():
    rng = np.random.default_rng(3)
    X = blob(rng, 50, [0, 0])
    m = SVDD(c_pos=0.2, sigma=1.0).fit(X, np.ones(50))
    back = SVDD.from_arrays({k: v.copy() for k, v in m.to_arrays().items()})
    Z = rng.normal(size=(30, 2))
    np.testing.assert_array_equal(back.decision_function(Z), m.decision_function(Z))


def test_errors():
    X = np.zeros((3, 2))
    with pytest.raises(ModelError, match="target"):
        SVDD().fit(X, -np.ones(3))
    with pytest.raises(ModelError, match="too small"):
        SVDD(c_pos=0.1).fit(X, np.ones(3))
    with pytest.raises(ModelError, match="not fitted"):
        SVDD().decision_function(X)
    m = SVDD(c_pos=1.0).fit(np.random.default_rng(0).normal(size=(5, 2)), np.ones(5))
    with pytest.raises(ModelError, match="expects 2 features"):
        m.decision_function(np.zeros((1, 3)))
    with pytest.raises(ModelError, match="not an SVDD"):
        SVDD.from_arrays({"support": np.zeros((1, 2))})


def test_smo_reaches_the_osqp_optimum():
    from pomona.people.svdd import dual_objective

    rng = np.random.default_rng(4)
    X = np.vstack((blob(rng, 150, [0, 0], 0.7), blob(rng, 60, [1.2, 0.4], 0.4)))
    y = np.r_[np.ones(150), -np.ones(60)]
    K = gaussian_kernel(X, X, 0.9)
    a = SVDD(c_pos=0.03, c_neg=0.2, sigma=0.9, solver="smo").fit(X, y)
    b = SVDD(c_pos=0.03, c_neg=0.2, sigma=0.9, solver="osqp").fit(X, y)

    def beta(m):
        full = np.zeros(len(X))
        idx = [int(np.flatnonzero(np.all(X == s, axis=1))[0]) for s in m.support]
        full[idx] = m.coef
        return full

    fa, fb = dual_objective(K, beta(a)), dual_objective(K, beta(b))
    assert fa <= fb + 1e-6  # SMO is at least as good as OSQP's solution
    assert fa == pytest.approx(fb, abs=1e-4)
    Z = rng.uniform(-2, 3, size=(300, 2))
    np.testing.assert_allclose(a.decision_function(Z), b.decision_function(Z), atol=2e-3)
    assert np.mean(a.predict(Z) == b.predict(Z)) > 0.99


def _near_duplicates(rng, n_pos=300, n_neg=150):
    """Targets and negatives on a few tight clusters: a near-singular Gaussian kernel (SMO's slow case)."""
    centres = rng.normal(size=(12, 2))
    Xp = centres[rng.integers(0, 12, n_pos)] + rng.normal(size=(n_pos, 2)) * 0.02
    Xn = centres[rng.integers(0, 12, n_neg)] + rng.normal(size=(n_neg, 2)) * 0.02 + 0.15
    return np.vstack((Xp, Xn)), np.r_[np.ones(n_pos), -np.ones(n_neg)]


def test_face_steps_reach_the_plain_smo_optimum_on_an_ill_conditioned_kernel():
    from pomona.people.svdd import _smo, dual_objective

    X, y = _near_duplicates(np.random.default_rng(5))
    K = gaussian_kernel(X, X, 0.3)
    ub = np.where(y > 0, 0.05, 0.2)
    plain = _smo(K, y, ub, 1e-7, polish_every=0)  # 0: SMO steps only
    faced = _smo(K, y, ub, 1e-7, polish_every=50)
    for beta in (plain, faced):
        assert beta.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.all(beta[y > 0] >= -1e-15) and np.all(beta[y > 0] <= 0.05 + 1e-15)
        assert np.all(beta[y < 0] <= 1e-15) and np.all(beta[y < 0] >= -0.2 - 1e-15)
    assert dual_objective(K, faced) <= dual_objective(K, plain) + 1e-9
    # the KKT gap of the result: no pair of variables can still move downhill by more than the tolerance
    g = 2.0 * K @ faced - np.diag(K)
    lo, hi = np.where(y > 0, 0.0, -ub), np.where(y > 0, ub, 0.0)
    up, down = faced < hi - 1e-12, faced > lo + 1e-12
    assert g[down].max() - g[up].min() < 1e-7


def test_a_face_step_never_increases_the_objective():
    from pomona.people.svdd import _face_step, dual_objective

    rng = np.random.default_rng(6)
    X, y = _near_duplicates(rng, 80, 40)
    K = gaussian_kernel(X, X, 0.5)
    ub = np.where(y > 0, 0.1, 0.1)
    lo, hi = np.where(y > 0, 0.0, -ub), np.where(y > 0, ub, 0.0)
    for _ in range(20):
        beta = np.where(y > 0, rng.uniform(0.0, 0.03, len(y)), -rng.uniform(0.0, 0.01, len(y)))
        beta[rng.uniform(size=len(y)) < 0.3] = 0.0  # some variables at a bound
        beta[y > 0] *= (1.0 - beta[y < 0].sum()) / beta[y > 0].sum()  # Σβ = 1
        assert np.all(beta >= lo) and np.all(beta <= hi)
        before = dual_objective(K, beta)
        moved = _face_step(K, np.diag(K).copy(), beta, lo, hi, 1e-12)
        assert dual_objective(K, beta) <= before + 1e-12
        assert beta.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.all(beta >= lo - 1e-15) and np.all(beta <= hi + 1e-15)
        assert moved
