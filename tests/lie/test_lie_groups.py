"""Group structure of so3 and se3 over random elements and batch shapes: group axioms,
hat/vee and the bracket, Ad/ad/coAd, exp against scipy's expm, batching and broadcasting."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings

from lie_testing import (
    GROUP_IDS,
    GROUPS,
    assert_batched_equals_elementwise,
    batch_shapes,
    check,
    maxabs,
    norm_inf,
    random_element,
    random_xi,
    seeds,
    w_regimes,
    wnorm,
)
from msvi.lie import se3, so3

SETTINGS = settings(max_examples=30, deadline=None)
WMAX = 10.0  # exp, Ad, ad are defined on all of g; test well past the domain of log


def mat_size(G):
    return 3 if G is so3 else 4


@functools.partial(jax.jit, static_argnums=0)
def outputs(G, g, h, k, xi, zeta, mu, s1):
    """Everything the properties below compare, for one batch (compiled once per shape)."""
    gi = G.inverse(g)
    Adg, Adh = G.Ad(g), G.Ad(h)
    return dict(
        gh_k=G.compose(G.compose(g, h), k),
        g_hk=G.compose(g, G.compose(h, k)),
        e=G.identity(g.shape[:-2]),
        eg=G.compose(G.identity(g.shape[:-2]), g),
        ge=G.compose(g, G.identity(g.shape[:-2])),
        gi=gi,
        g_gi=G.compose(g, gi),
        gi_g=G.compose(gi, g),
        inv_gh=G.inverse(G.compose(g, h)),
        hi_gi=G.compose(G.inverse(h), gi),
        gii=G.inverse(gi),
        X=G.hat(xi),
        vee_X=G.vee(G.hat(xi)),
        ad_xi=G.ad(xi),
        bracket=G.vee(G.hat(xi) @ G.hat(zeta) - G.hat(zeta) @ G.hat(xi)),
        coad=G.coad(xi, mu),
        exp=G.exp(xi),
        Adg=Adg,
        Adh=Adh,
        Ad_gh=G.Ad(G.compose(g, h)),
        Ad_gi=G.Ad(gi),
        conj=G.vee(G.compose(G.compose(g, G.hat(xi)), gi)),
        # ad is the derivative of Ad: d/ds Ad(g exp(s xi)) at s = 0, and along exp(s xi)
        dAd0=jax.jvp(lambda s: G.Ad(G.compose(g, G.exp(s * xi))), (0.0,), (1.0,))[1],
        dAd1=jax.jvp(lambda s: G.Ad(G.exp(s * xi)), (s1,), (1.0,))[1],
        Ad1=G.Ad(G.exp(s1 * xi)),
        coAd=G.coAd(g, mu),
        coAd_gh=G.coAd(G.compose(g, h), mu),
        coAd_h_coAd_g=G.coAd(h, G.coAd(g, mu)),
    )


def draw(G, seed, shape, regime, wmax=WMAX):
    rng = np.random.default_rng(seed)
    (g, tg), (h, th), (k, tk) = (random_element(rng, G, shape) for _ in range(3))
    xi = random_xi(rng, shape, regime, G.dim, wmax)
    zeta = random_xi(rng, shape, "unit", G.dim, WMAX)
    mu = random_xi(rng, shape, "unit", G.dim, WMAX)
    s1 = rng.uniform(0.1, 1.0)
    inputs = (g, h, k, xi, zeta, mu, s1)
    return rng, inputs, {k: np.asarray(v) for k, v in outputs(G, *inputs).items()}, (tg, th, tk)


@pytest.mark.parametrize("G", GROUPS, ids=GROUP_IDS)
@SETTINGS
@given(seed=seeds, shape=batch_shapes)
def test_group_axioms(G, seed, shape):
    _, (g, h, k, *_), o, (tg, th, tk) = draw(G, seed, shape, "zero")
    wn = np.maximum(np.maximum(tg, th), tk)
    check(G, "associativity", o["gh_k"], o["g_hk"], norm_inf(g) * norm_inf(h) * maxabs(k, 2), wn, 2)
    assert o["e"].shape == g.shape and o["e"].dtype == np.float64
    np.testing.assert_array_equal(o["e"], np.broadcast_to(np.eye(mat_size(G)), g.shape))
    check(G, "identity (left)", o["eg"], g, maxabs(g, 2), tg, 2)
    check(G, "identity (right)", o["ge"], g, maxabs(g, 2), tg, 2)
    check(G, "inverse (right)", o["g_gi"], o["e"], norm_inf(g) * maxabs(o["gi"], 2), tg, 2)
    check(G, "inverse (left)", o["gi_g"], o["e"], norm_inf(o["gi"]) * maxabs(g, 2), tg, 2)
    check(
        G,
        "inverse of product",
        o["inv_gh"],
        o["hi_gi"],
        norm_inf(g) * maxabs(h, 2),
        np.maximum(tg, th),
        2,
    )
    check(G, "inverse involution", o["gii"], g, maxabs(g, 2), tg, 2)


@pytest.mark.parametrize("G", GROUPS, ids=GROUP_IDS)
@SETTINGS
@given(seed=seeds, shape=batch_shapes, regime=w_regimes)
def test_hat_vee_bracket(G, seed, shape, regime):
    _, (g, h, k, xi, zeta, mu, s1), o, _ = draw(G, seed, shape, regime)
    n = mat_size(G)
    assert o["X"].shape == (*shape, n, n)
    np.testing.assert_array_equal(o["vee_X"], xi)  # exact: vee reads the entries hat wrote
    X = o["X"]
    assert np.all(X[..., :3, :3] == -np.swapaxes(X[..., :3, :3], -1, -2))
    if G is se3:
        np.testing.assert_array_equal(X[..., 3, :], 0.0)
    wn = wnorm(xi)
    size = maxabs(xi, 1) * maxabs(zeta, 1)
    check(G, "ad = bracket", o["ad_xi"] @ zeta[..., None], o["bracket"][..., None], 2 * size, wn, 2)
    check(G, "coad = ad^T", o["coad"][..., None], np.swapaxes(o["ad_xi"], -1, -2) @ mu[..., None],
          maxabs(xi, 1) * maxabs(mu, 1), wn, 2)
    if G is so3:
        check(G, "hat = cross", X @ zeta[..., None], np.cross(xi, zeta)[..., None], 2 * size, wn, 2)


@pytest.mark.parametrize("G", GROUPS, ids=GROUP_IDS)
@SETTINGS
@given(seed=seeds, shape=batch_shapes, regime=w_regimes)
def test_exp_matches_expm(G, seed, shape, regime):
    # |omega| <= pi: beyond, scipy's scaling and squaring itself loses orthogonality (2.7e-13
    # at |omega| = 8.3, where the Rodrigues formula stays orthogonal to 2e-16)
    _, (g, h, k, xi, *_), o, _ = draw(G, seed, shape, regime, wmax=np.pi)
    n = mat_size(G)
    expected = scipy.linalg.expm(o["X"].reshape(-1, n, n)).reshape(*shape, n, n)
    assert o["exp"].shape == expected.shape and o["exp"].dtype == np.float64
    check(G, "exp = expm", o["exp"], expected, maxabs(expected, 2), wnorm(xi), 2)


@pytest.mark.parametrize("G", GROUPS, ids=GROUP_IDS)
@SETTINGS
@given(seed=seeds, shape=batch_shapes, regime=w_regimes)
def test_adjoint_and_coadjoint(G, seed, shape, regime):
    _, (g, h, k, xi, zeta, mu, s1), o, (tg, th, _) = draw(G, seed, shape, regime)
    Adg, Adh, ad = o["Adg"], o["Adh"], o["ad_xi"]
    wn = np.maximum(tg, th)
    check(
        G,
        "Ad = conjugation",
        Adg @ xi[..., None],
        o["conj"][..., None],
        norm_inf(Adg) * maxabs(xi, 1),
        tg,
        2,
    )
    check(G, "Ad homomorphism", o["Ad_gh"], Adg @ Adh, norm_inf(Adg) * maxabs(Adh, 2), wn, 2)
    check(G, "Ad of inverse", o["Ad_gi"] @ Adg, np.broadcast_to(np.eye(G.dim), Adg.shape),
          norm_inf(o["Ad_gi"]) * maxabs(Adg, 2), tg, 2)
    if G is se3:  # the fixed block convention Ad_g = [[R, 0], [hat(p) R, R]]
        R, p = g[..., :3, :3], g[..., :3, 3]
        np.testing.assert_array_equal(Adg[..., :3, :3], R)
        np.testing.assert_array_equal(Adg[..., 3:, 3:], R)
        np.testing.assert_array_equal(Adg[..., :3, 3:], 0.0)
        check(G, "Ad lower block", Adg[..., 3:, :3], np.cross(p[..., :, None], R, axis=-2),
              maxabs(p, 1), tg, 2)
    check(
        G,
        "ad = d/ds Ad(g exp(s xi)) at 0",
        o["dAd0"],
        Adg @ ad,
        norm_inf(Adg) * maxabs(ad, 2),
        tg,
        2,
    )
    check(
        G,
        "ad = d/ds Ad(exp(s xi))",
        o["dAd1"],
        ad @ o["Ad1"],
        norm_inf(ad) * maxabs(o["Ad1"], 2),
        s1 * wnorm(xi),
        2,
    )
    cmu = o["coAd"]
    check(G, "coAd = Ad^T", cmu[..., None], np.swapaxes(Adg, -1, -2) @ mu[..., None],
          norm_inf(np.swapaxes(Adg, -1, -2)) * maxabs(mu, 1), tg, 2)
    lhs = np.sum(cmu * zeta, axis=-1)
    rhs = np.sum(mu * (Adg @ zeta[..., None])[..., 0], axis=-1)
    check(
        G, "coAd pairing", lhs, rhs, G.dim * maxabs(mu, 1) * norm_inf(Adg) * maxabs(zeta, 1), tg, 0
    )
    check(G, "coAd anti-homomorphism", o["coAd_gh"], o["coAd_h_coAd_g"],
          norm_inf(Adg) * norm_inf(Adh) * maxabs(mu, 1), wn, 1)


@pytest.mark.parametrize("G", GROUPS, ids=GROUP_IDS)
@SETTINGS
@given(seed=seeds, shape=batch_shapes.filter(bool), regime=w_regimes)
def test_batched_equals_elementwise(G, seed, shape, regime):
    rng, inputs, o, _ = draw(G, seed, shape, regime)
    idx = tuple(int(rng.integers(0, n)) for n in shape)
    single = outputs(G, *(x if np.ndim(x) == 0 else x[idx] for x in inputs))
    assert_batched_equals_elementwise(o, single, idx, G.__name__)


@pytest.mark.parametrize("G", GROUPS, ids=GROUP_IDS)
def test_broadcasting(G):
    rng = np.random.default_rng(0)
    n = mat_size(G)
    g, _ = random_element(rng, G, (5, 1))
    h, _ = random_element(rng, G, (3,))
    gh = G.compose(g, h)
    assert gh.shape == (5, 3, n, n)
    np.testing.assert_allclose(np.asarray(gh), g @ h, rtol=0, atol=1e-13)
    mu = rng.normal(size=(2, 1, 1, G.dim))
    assert G.coAd(g, mu).shape == (2, 5, 1, G.dim)
    xi, mu = rng.normal(size=(4, 1, G.dim)), rng.normal(size=(3, G.dim))
    assert G.coad(xi, mu).shape == (4, 3, G.dim)
    assert G.identity().shape == (n, n)
    assert G.identity((2, 3)).shape == (2, 3, n, n)
    assert G.identity().dtype == jnp.float64
    assert G.exp(np.zeros(G.dim, dtype=int)).dtype == jnp.float64  # integers are promoted


def test_se3_from_rotation_translation():
    rng = np.random.default_rng(1)
    R = rng.normal(size=(5, 1, 3, 3))
    p = rng.normal(size=(4, 3))
    g = se3.from_rotation_translation(R, p)
    assert g.shape == (5, 4, 4, 4)
    np.testing.assert_array_equal(np.asarray(se3.rotation(g)), np.broadcast_to(R, (5, 4, 3, 3)))
    np.testing.assert_array_equal(np.asarray(se3.translation(g)), np.broadcast_to(p, (5, 4, 3)))
    np.testing.assert_array_equal(
        np.asarray(g[..., 3, :]), np.broadcast_to([0, 0, 0, 1.0], (5, 4, 4))
    )
