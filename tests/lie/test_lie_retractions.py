"""Retractions (Cayley, exponential) on so3 and se3, over random elements and batch shapes:
inverse pairs, the right-trivialized differential (4.1) against autodiff, and the identities
the Lie group DCEL equations (4.3)-(4.10) rely on."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings

from lie_testing import (
    RETRACTION_IDS,
    RETRACTIONS,
    assert_batched_equals_elementwise,
    batch_shapes,
    check,
    directions,
    maxabs,
    norm_inf,
    random_element,
    random_xi,
    rodrigues,
    homogeneous,
    seeds,
    w_regimes,
    wmax_of,
    wnorm,
)
from msvi.lie import Cayley, Exponential, Retraction, se3, so3
from msvi.lie import retractions as retractions_module

SETTINGS = settings(max_examples=30, deadline=None)
retraction_params = pytest.mark.parametrize("tau", RETRACTIONS, ids=RETRACTION_IDS)


def mat_size(tau):
    return 3 if tau.group is so3 else 4


def _flat_map(f, x, core_ndim):
    """``jax.vmap(f)`` over the flattened batch axes of ``x``, reshaped back."""
    batch = x.shape[: x.ndim - core_ndim]
    y = jax.vmap(f)(x.reshape(-1, *x.shape[x.ndim - core_ndim :]))
    return y.reshape(*batch, *y.shape[1:])


@functools.partial(jax.jit, static_argnums=0)  # the retraction is a static (hashable) argument
def outputs(tau, xi, g):
    """The batched quantities compared below (compiled once per retraction and batch shape)."""
    G = tau.group
    T = tau.tau(xi)
    Tinv = G.inverse(T)
    dt, dti = tau.dtau(xi), tau.dtau_inv(xi)
    AdT = G.Ad(T)
    return dict(
        T=T,
        tau_inv_T=tau.tau_inv(T),
        tau_inv_g=tau.tau_inv(g),
        tau_tau_inv_g=tau.tau(tau.tau_inv(g)),
        dt=dt,
        dti=dti,
        dt_dti=dt @ dti,
        dti_dt=dti @ dt,
        AdT=AdT,
        AdT_xi=(AdT @ xi[..., None])[..., 0],
        dti_neg=tau.dtau_inv(-xi),
        dt_neg=tau.dtau(-xi),
        AdTinv=G.Ad(Tinv),
    )


N_FLAT = 8  # autodiff references on a fixed flat batch: one compilation per retraction


@functools.partial(jax.jit, static_argnums=0)
def autodiff(tau, xi):
    """Autodiff references for ``xi: (N_FLAT, d)``, one element at a time (vmap)."""
    G, d = tau.group, tau.dim
    T = tau.tau(xi)
    Tinv = G.inverse(T)
    # (4.1): column k of dtau_xi is vee((d tau/d xi_k) tau(xi)^{-1})
    J = jax.vmap(jax.jacfwd(tau.tau))(xi)  # (N, n, n, d)
    dt_ad = jnp.stack([G.vee(J[..., k] @ Tinv) for k in range(d)], axis=-1)
    # right-trivialized derivative of tau^{-1} at g = tau(xi): column k is T_g tau^{-1}(hat(e_k) g)
    Jinv = jax.vmap(jax.jacfwd(tau.tau_inv))(T)  # (N, d, n, n)
    E = G.hat(jnp.eye(d))  # (d, n, n)
    dti_ad = jnp.stack(
        [jnp.sum(Jinv * (E[k] @ T)[..., None, :, :], axis=(-2, -1)) for k in range(d)], axis=-1
    )
    # reverse mode through tau_inv o tau (the identity)
    rev = jax.vmap(jax.jacrev(lambda x: tau.tau_inv(tau.tau(x))))(xi)
    return dict(dt_ad=dt_ad, dti_ad=dti_ad, rev=rev)


def autodiff_batched(tau, xi):
    """``autodiff`` on a batch of any shape of at most N_FLAT elements (padded with zeros)."""
    shape = xi.shape[:-1]
    flat = xi.reshape(-1, tau.dim)
    assert flat.shape[0] <= N_FLAT
    padded = np.concatenate([flat, np.zeros((N_FLAT - flat.shape[0], tau.dim))])
    out = autodiff(tau, padded)
    return {k: np.asarray(v)[: flat.shape[0]].reshape(*shape, *v.shape[1:]) for k, v in out.items()}


def draw(tau, seed, shape, regime):
    rng = np.random.default_rng(seed)
    xi = random_xi(rng, shape, regime, tau.dim, wmax_of(tau))
    # elements in the domain of tau^{-1}: rotation angle <= 2 atan(wmax/2) (< pi)
    angle_max = 2 * np.arctan(wmax_of(tau) / 2) if isinstance(tau, Cayley) else wmax_of(tau)
    g, angle = random_element(rng, tau.group, shape, regime, angle_max)
    o = {k: np.asarray(v) for k, v in outputs(tau, xi, g).items()}
    return rng, xi, g, angle, o


@retraction_params
@SETTINGS
@given(seed=seeds, shape=batch_shapes, regime=w_regimes)
def test_inverse_pair(tau, seed, shape, regime):
    """tau_inv(tau(xi)) = xi and tau(tau_inv(g)) = g in the domain; tau(xi) lies in G."""
    _, xi, g, angle, o = draw(tau, seed, shape, regime)
    n = mat_size(tau)
    assert o["T"].shape == (*shape, n, n) and o["tau_inv_g"].shape == (*shape, tau.dim)
    wn = wnorm(xi)
    check(tau, "tau_inv(tau(xi)) = xi", o["tau_inv_T"], xi, maxabs(xi, 1), wn, 1)
    check(tau, "tau(tau_inv(g)) = g", o["tau_tau_inv_g"], g, maxabs(g, 2), angle, 2)
    R = o["T"][..., :3, :3]
    check(
        tau,
        "tau(xi) is a rotation",
        np.swapaxes(R, -1, -2) @ R,
        np.broadcast_to(np.eye(3), R.shape),
        1.0,
        wn,
        2,
    )
    if n == 4:
        np.testing.assert_array_equal(
            o["T"][..., 3, :], np.broadcast_to([0, 0, 0, 1.0], (*shape, 4))
        )


@retraction_params
@SETTINGS
@given(seed=seeds, shape=batch_shapes, regime=w_regimes)
def test_dtau_times_dtau_inv(tau, seed, shape, regime):
    _, xi, _, _, o = draw(tau, seed, shape, regime)
    eye = np.broadcast_to(np.eye(tau.dim), o["dt"].shape)
    wn = wnorm(xi)
    check(
        tau, "dtau dtau_inv = I", o["dt_dti"], eye, norm_inf(o["dt"]) * maxabs(o["dti"], 2), wn, 2
    )
    check(
        tau, "dtau_inv dtau = I", o["dti_dt"], eye, norm_inf(o["dti"]) * maxabs(o["dt"], 2), wn, 2
    )


@retraction_params
@SETTINGS
@given(seed=seeds, shape=batch_shapes, regime=w_regimes)
def test_dtau_is_right_trivialized_derivative(tau, seed, shape, regime):
    """(4.1): dtau_xi(eta) = (T tau . eta) tau(xi)^{-1}, and dtau_inv_xi(eta) = T tau^{-1}(eta g);
    reverse mode: jacrev(tau_inv o tau) = I."""
    _, xi, _, _, o = draw(tau, seed, shape, regime)
    ref = autodiff_batched(tau, xi)
    wn = wnorm(xi)
    check(tau, "dtau = autodiff", o["dt"], ref["dt_ad"], maxabs(ref["dt_ad"], 2), wn, 2)
    check(
        tau,
        "dtau_inv = autodiff of tau_inv",
        o["dti"],
        ref["dti_ad"],
        maxabs(ref["dti_ad"], 2),
        wn,
        2,
    )
    eye = np.broadcast_to(np.eye(tau.dim), o["dt"].shape)
    scale = norm_inf(o["dti"]) * maxabs(o["dt"], 2)
    check(tau, "jacrev(tau_inv o tau) = I", ref["rev"], eye, scale, wn, 2)


@retraction_params
@SETTINGS
@given(seed=seeds, shape=batch_shapes, regime=w_regimes)
def test_adjoint_identities(tau, seed, shape, regime):
    """Ad_{tau(xi)} xi = xi, dtau_inv(-xi) = dtau_inv(xi) Ad_{tau(xi)},
    dtau(-xi) = Ad_{tau(xi)}^{-1} dtau(xi)."""
    _, xi, _, _, o = draw(tau, seed, shape, regime)
    wn = wnorm(xi)
    check(tau, "Ad(tau(xi)) xi = xi", o["AdT_xi"], xi, norm_inf(o["AdT"]) * maxabs(xi, 1), wn, 1)
    check(tau, "dtau_inv(-xi) = dtau_inv(xi) Ad(tau(xi))", o["dti_neg"], o["dti"] @ o["AdT"],
          norm_inf(o["dti"]) * maxabs(o["AdT"], 2), wn, 2)
    check(tau, "dtau(-xi) = Ad(tau(xi))^-1 dtau(xi)", o["dt_neg"], o["AdTinv"] @ o["dt"],
          norm_inf(o["AdTinv"]) * maxabs(o["dt"], 2), wn, 2)


@retraction_params
@SETTINGS
@given(seed=seeds, shape=batch_shapes.filter(bool), regime=w_regimes)
def test_batched_equals_elementwise(tau, seed, shape, regime):
    rng, xi, g, _, o = draw(tau, seed, shape, regime)
    idx = tuple(int(rng.integers(0, n)) for n in shape)
    assert_batched_equals_elementwise(o, outputs(tau, xi[idx], g[idx]), idx, repr(tau))


# -------------------------------------------------------------------------------------------
# derivatives of all orders are finite and exact at (and near) xi = 0


@functools.partial(jax.jit, static_argnums=0)
def at_zero(tau, xi):
    zero = jnp.zeros(tau.dim)
    return dict(
        d_dtau=jax.jacfwd(tau.dtau)(zero),
        d_dtau_rev=jax.jacrev(tau.dtau)(zero),
        d_dtau_inv=jax.jacfwd(tau.dtau_inv)(zero),
        d_dtau_inv_rev=jax.jacrev(tau.dtau_inv)(zero),
        second=jax.jacfwd(jax.jacfwd(lambda s: tau.tau(s * xi)))(0.0),
        hessian=jax.hessian(lambda x: jnp.sum(tau.tau(x) ** 2))(zero),
    )


@retraction_params
def test_derivatives_at_zero(tau):
    """Taylor coefficients at 0, exactly: dtau = I + ad/2 + ..., dtau_inv = I - ad/2 + ...,
    tau(s xi) = I + s X + s^2 X^2/2 + ... for both retractions (X = hat(xi)); all finite."""
    d = tau.dim
    E = np.eye(d)
    ad = np.stack([np.asarray(tau.group.ad(E[k])) for k in range(d)], axis=-1)  # (d, d, k)
    rng = np.random.default_rng(0)
    xi = random_xi(rng, (), "unit", d, 2.0)
    X = np.asarray(tau.group.hat(xi))
    o = {k: np.asarray(v) for k, v in at_zero(tau, xi).items()}
    np.testing.assert_array_equal(o["d_dtau"], ad / 2)
    np.testing.assert_array_equal(o["d_dtau_rev"], ad / 2)
    np.testing.assert_array_equal(o["d_dtau_inv"], -ad / 2)
    np.testing.assert_array_equal(o["d_dtau_inv_rev"], -ad / 2)
    np.testing.assert_allclose(o["second"], X @ X, rtol=0, atol=1e-15 * np.abs(X @ X).max())
    assert np.all(np.isfinite(o["hessian"]))


def test_log_at_angle_pi():
    """Rotations by pi: exp(log(g)) = g, |log| = pi (either sign of the axis is a logarithm)."""
    rng = np.random.default_rng(3)
    n = directions(rng, (64,))
    R = rodrigues(n, np.full(64, np.pi))
    g = homogeneous(R, rng.normal(size=(64, 3)))
    for G, x in ((so3, R), (se3, g)):
        w = np.asarray(jax.jit(G.log)(x))
        np.testing.assert_allclose(np.linalg.norm(w[..., :3], axis=-1), np.pi, rtol=1e-15)
        back = np.asarray(jax.jit(G.exp)(w))
        check(G, "exp(log(g)) = g at angle pi", back, x, maxabs(x, 2), np.pi, 2)


# -------------------------------------------------------------------------------------------
# the retraction objects


def test_retraction_objects():
    assert Cayley(se3) == Cayley(se3) and hash(Cayley(se3)) == hash(Cayley(se3))
    assert Cayley(se3) != Exponential(se3) and Cayley(se3) != Cayley(so3)
    assert {Cayley(so3), Cayley(so3), Exponential(so3)} == {Cayley(so3), Exponential(so3)}
    assert Cayley(so3).dim == 3 and Exponential(se3).dim == 6
    assert repr(Exponential(se3)) == "Exponential(se3)"
    assert retractions_module.cayley_se3 == Cayley(se3)
    assert retractions_module.exponential_so3 == Exponential(so3)
    with pytest.raises(Exception):
        Cayley(se3).group = so3  # frozen
    with pytest.raises(TypeError, match="lacks"):
        Cayley(np)  # not a group module
    with pytest.raises(TypeError):
        Retraction(so3)  # the base names no retraction
    # as a static argument of jit: one compilation per retraction, equal instances share it
    f = jax.jit(lambda tau, xi: tau.tau_inv(tau.tau(xi)), static_argnums=0)
    xi = np.array([0.1, -0.2, 0.3, 1.0, 2.0, 3.0])
    for tau in (Cayley(se3), Exponential(se3)):
        np.testing.assert_allclose(np.asarray(f(tau, xi)), xi, rtol=1e-14)
    # the methods delegate to the group functions
    np.testing.assert_array_equal(
        np.asarray(Cayley(se3).dtau_inv(xi)), np.asarray(se3.dcay_inv(xi))
    )
    np.testing.assert_array_equal(np.asarray(Exponential(se3).tau(xi)), np.asarray(se3.exp(xi)))
