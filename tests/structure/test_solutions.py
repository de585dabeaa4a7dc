"""Structure along solutions: the multisymplectic form formula (3.10), symplecticity of the
time and space evolutions for every boundary case of Props. 3.5-3.7 and 3.9-3.11, the
Noether theorems (3.13)-(3.15) and Theorem 3.13."""

import numpy as np
import pytest

from msvi import DiscreteLagrangian, Grid, solve_spacetime
from msvi.models import elastic_string, helix, kink, sine_gordon
from msvi.solvers import space_evolution, time_evolution
from msvi.structure import (local_noether, momentum_maps, multisymplectic_form_formula,
                            noether_rectangle, rotations, space_momentum_change,
                            space_momentum_maps, space_symplectic_form, symplecticity_defect,
                            time_momentum_change, time_momentum_maps, time_symplectic_form)

from structure_helpers import coupled_density, first_variations


def string_start(g):
    q0 = helix(g.positions)
    return q0, q0 + g.dt * np.cross([0.3, 0.1, 1.0], q0)


def kink_start(g):
    exact = kink(velocity=0.4)
    return np.asarray(exact(0.0, g.positions)), np.asarray(exact(g.dt, g.positions))


CASES = {
    "sine-gordon": (sine_gordon(), Grid(N=40, A=30, dt=0.05, ds=0.1, s0=-1.5), kink_start),
    "string": (elastic_string(), Grid(N=40, A=20, dt=0.02, ds=0.05), string_start),
    "coupled": (DiscreteLagrangian(coupled_density), Grid(N=30, A=20, dt=0.05, ds=0.1, s0=-1.0),
                kink_start),
}


@pytest.mark.parametrize("name", CASES)
def test_multisymplectic_form_formula_on_first_variations(name):
    """(3.10) on the whole grid and on random rectangles, to 1e-11 relative."""
    lag, g, start = CASES[name]
    phi, (V, W) = first_variations(time_evolution(lag, g), *start(g), seed=1)
    value, scale = multisymplectic_form_formula(lag, g, phi, V, W)
    assert abs(float(value)) <= 1e-11 * float(scale)
    rng = np.random.default_rng(2)
    for _ in range(5):
        K, L = sorted(rng.choice(g.N, 2, replace=False))
        B, C = sorted(rng.choice(g.A, 2, replace=False))
        value, scale = multisymplectic_form_formula(lag, g, phi, V, W, region=(K, L, B, C))
        assert abs(float(value)) <= 1e-11 * float(scale)
    # negative control: a variation that is not a first variation breaks the formula
    noise = np.random.default_rng(3).standard_normal(np.shape(V))
    value, scale = multisymplectic_form_formula(lag, g, phi, V + 1e-3 * noise, W)
    assert abs(float(value)) >= 1e-6 * float(scale)


def _time_defect(lag, g, phi, V, W):
    values, other, scale = time_symplectic_form(lag, g, phi, V, W)
    return symplecticity_defect(values, scale)


def _space_defect(lag, g, phi, V, W):
    values, other, scale = space_symplectic_form(lag, g, phi, V, W)
    return symplecticity_defect(values, scale)


def test_prop_3_5_time_evolution_with_zero_traction_is_symplectic_on_M():
    lag, g, start = CASES["string"]
    phi, (V, W) = first_variations(time_evolution(lag, g), *start(g), seed=4)
    assert _time_defect(lag, g, phi, V, W) <= 1e-11
    # negative control: breaking the first variation at one level shows up
    V_bad = V.at[g.N // 2].add(1e-3)
    assert _time_defect(lag, g, phi, V_bad, W) >= 1e-6


def test_prop_3_9_space_evolution_with_zero_momentum_is_symplectic_on_M():
    lag, g = CASES["string"][0], Grid(N=20, A=20, dt=0.05, ds=0.05)
    t = g.times[:, None]
    phi0 = np.concatenate([0.1 * np.sin(t), 0.1 * np.cos(t), 0.0 * t], axis=1)
    phi1 = phi0 + np.array([0.0, 0.0, g.ds * 1.05])
    phi, (V, W) = first_variations(space_evolution(lag, g), phi0, phi1, seed=5)
    assert _space_defect(lag, g, phi, V, W) <= 1e-11


def _class_solution(cls, g, constant):
    """A sine-Gordon solution of boundary class A, B or C whose data are constant along the
    sides ``constant`` ("columns" a = 0, A or "rows" j = 0, N): the restricted spaces M_0."""
    lag = sine_gordon()
    guess = np.zeros(g.shape)
    if constant == "columns":
        guess[0], guess[-1] = np.linspace(0.3, 2.5, g.A + 1), np.linspace(0.3, 2.5, g.A + 1) ** 1.2
        guess[:, 0], guess[:, -1] = 0.3, 2.5
    else:
        guess[:, 0], guess[:, -1] = np.linspace(1.0, 1.6, g.N + 1), np.cos(g.times)
        guess[0], guess[-1] = 1.0, 1.6
    if cls == "C":
        guess[1:-1, 1:-1] = np.linspace(0.3, 2.5, g.A + 1)[1:-1]
    sol = solve_spacetime(lag, g, guess, fixed=cls)
    return lag, sol.phi


@pytest.mark.parametrize("prop, cls", [("3.6", "C"), ("3.7", "A")])
def test_props_3_6_3_7_time_evolution_on_M0(prop, cls):
    """Time-independent values at a = 0, A: the time evolution on M_0^{A+1} x M_0^{A+1} of a
    class C (Prop. 3.6) or class A (Prop. 3.7) solution is symplectic."""
    g = Grid(N=24, A=17, dt=0.05, ds=0.1)
    lag, phi_bvp = _class_solution(cls, g, "columns")
    evolve = time_evolution(lag, g, left=phi_bvp[0, 0], right=phi_bvp[0, -1])
    fixed = np.zeros(g.A + 1, dtype=bool)
    fixed[[0, -1]] = True
    phi, (V, W) = first_variations(evolve, phi_bvp[0], phi_bvp[1], seed=6, fixed=fixed)
    assert np.abs(np.asarray(phi) - phi_bvp).max() <= 1e-9  # the march is that solution
    assert np.all(np.asarray(V)[:, [0, -1]] == 0.0)          # variations tangent to M_0
    assert _time_defect(lag, g, phi, V, W) <= 1e-11


@pytest.mark.parametrize("prop, cls", [("3.10", "B"), ("3.11", "A")])
def test_props_3_10_3_11_space_evolution_on_M0(prop, cls):
    g = Grid(N=17, A=24, dt=0.1, ds=0.05)
    lag, phi_bvp = _class_solution(cls, g, "rows")
    evolve = space_evolution(lag, g, initial=phi_bvp[0, 0], final=phi_bvp[-1, 0])
    fixed = np.zeros(g.N + 1, dtype=bool)
    fixed[[0, -1]] = True
    phi, (V, W) = first_variations(evolve, phi_bvp[:, 0], phi_bvp[:, 1], seed=7, fixed=fixed)
    assert np.abs(np.asarray(phi) - phi_bvp).max() <= 1e-9
    assert np.all(np.asarray(V)[[0, -1], :] == 0.0)
    assert _space_defect(lag, g, phi, V, W) <= 1e-11


def rectangle_3_15(J, K, L, B, C):
    """(3.15) written out term by term, from the momentum maps J[k, j, a]."""
    total = 0.0
    for j in range(K + 1, L + 1):
        total = total + J[0, j, B] + J[1, j - 1, B] + J[2, j, C]
    for a in range(B + 1, C + 1):
        total = total + J[0, K, a] + J[1, L, a] + J[2, K, a - 1]
    return total + J[0, K, B] + J[1, L, B] + J[2, K, C]


def test_global_noether_on_random_rectangles_and_a_negative_control():
    lag, g, start = CASES["string"]
    phi, _ = first_variations(time_evolution(lag, g), *start(g), seed=8, n=1)
    sym = rotations()
    local, local_scale = local_noether(lag, g, phi, sym)
    assert np.abs(np.asarray(local)).max() <= 1e-13 * np.asarray(local_scale).max()
    J = np.asarray(momentum_maps(lag, g, phi, sym))
    rng = np.random.default_rng(9)
    for _ in range(12):
        K, L = sorted(rng.choice(g.N, 2, replace=False))
        B, C = sorted(rng.choice(g.A, 2, replace=False))
        value, scale = (np.asarray(x) for x in noether_rectangle(lag, g, phi, sym, (K, L, B, C)))
        np.testing.assert_allclose(value, rectangle_3_15(J, K, L, B, C), rtol=0,
                                   atol=1e-14 * scale.max())
        assert np.abs(value).max() <= 1e-11 * scale.max()

    # an anisotropic anchor breaks the rotational symmetry: (3.15) fails visibly
    def anisotropic(y0, y1, y2, dt, ds):
        return lag.density(y0, y1, y2, dt, ds) - dt * ds * 0.3 * y0[0] ** 2

    broken = DiscreteLagrangian(anisotropic, (3,))
    phi_b, _ = first_variations(time_evolution(broken, g), *start(g), seed=8, n=1)
    value, scale = (np.asarray(x) for x in noether_rectangle(broken, g, phi_b, sym, (2, 30, 3, 15)))
    assert np.abs(value).max() >= 1e-6 * scale.max()


def test_theorem_3_13_zero_traction_conserves_J_L_and_J_N_changes_by_3_31():
    lag, g, start = CASES["string"]
    phi, _ = first_variations(time_evolution(lag, g), *start(g), seed=10, n=1)
    sym = rotations()
    Jm, Jp, scale = (np.asarray(x) for x in time_momentum_maps(lag, g, phi, sym))
    size = scale.max()
    assert np.abs(Jp - Jp[0]).max() <= 1e-11 * size and np.abs(Jm - Jp).max() <= 1e-11 * size
    Nm, Np, nscale = (np.asarray(x) for x in space_momentum_maps(lag, g, phi, sym))
    for B, C in [(0, g.A - 1), (2, 15), (5, 6)]:
        change = Np[C] - Nm[B]
        predicted = np.asarray(space_momentum_change(lag, g, phi, sym, B, C))
        assert np.abs(change - predicted).max() <= 1e-11 * nscale.max()
        assert np.abs(change).max() >= 1e-4 * nscale.max()  # J_N is not conserved here


def test_theorem_3_13_zero_momentum_conserves_J_N_and_J_L_changes_by_3_32():
    lag, g = CASES["string"][0], Grid(N=20, A=20, dt=0.05, ds=0.05)
    t = g.times[:, None]
    phi0 = np.concatenate([0.1 * np.sin(t), 0.1 * np.cos(t), 0.0 * t], axis=1)
    phi1 = phi0 + np.array([0.02, 0.0, g.ds * 1.05])
    phi, _ = first_variations(space_evolution(lag, g), phi0, phi1, seed=11, n=1)
    sym = rotations()
    Nm, Np, scale = (np.asarray(x) for x in space_momentum_maps(lag, g, phi, sym))
    assert np.abs(Np - Np[0]).max() <= 1e-11 * scale.max()
    Jm, Jp, tscale = (np.asarray(x) for x in time_momentum_maps(lag, g, phi, sym))
    for K, L in [(0, g.N - 1), (3, 12)]:
        change = Jp[L] - Jm[K]
        predicted = np.asarray(time_momentum_change(lag, g, phi, sym, K, L))
        assert np.abs(change - predicted).max() <= 1e-11 * tscale.max()
        assert np.abs(change).max() >= 1e-4 * tscale.max()
