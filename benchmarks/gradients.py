"""Derivatives, ensembles and identification: their cost beside the forward march.

    python benchmarks/gradients.py [--repeat 5] [--batch 64]

On the shipped rubber cantilever (40 triangle elements, closed-form step, dt = 1e-4, 2 s:
20 000 steps) and its 20-element version, measured in one process after compilation (best of
``--repeat``), each figure printed beside the one it is compared with:

1. the forward flow (``msvi.time_flow``) against ``jax.grad`` of the tip's final height with
   respect to ``(E, G, dt)`` and the initial velocities (reverse mode through every step),
   compiled at XLA's defaults and with :data:`msvi.FAST_COMPILE`, and with respect to the
   initial velocities alone (what the scalar constants' cotangents cost), the four programs
   run alternately;
2. ``jax.vmap`` over ``--batch`` cantilevers released from different curvatures against the
   same number of separate flows, at 0.2 s;
3. (``--batch-scaling`` alone) the time per step of one flow and of a vmapped batch for
   ``A = 5, 10, 40`` and batches of 8 and 64: what a batch saves;
4. the identification of ``E`` and ``G`` of the 20-element cantilever from a noiseless tip
   trajectory (``tests/test_inverse.py``'s experiment), wall time including compilation, in a
   fresh process (run ``python benchmarks/gradients.py --fit-only``).
"""

from __future__ import annotations

import time

STARTED = time.perf_counter()       # before the imports: the identification's wall time

import argparse  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import msvi  # noqa: E402
from msvi import Grid  # noqa: E402
from msvi.lie import Cayley, se3  # noqa: E402
from msvi.models.beam import Beam, CrossSection, Material, from_strain  # noqa: E402
from msvi.models.beam.params import section_params  # noqa: E402
from msvi.models.beam.scenarios import HORIZONTAL  # noqa: E402

RUBBER = {"E": 1e6, "G": 1e6 / 2.9, "rho": 1100.0}


def best(fn, repeat):
    jax.block_until_ready(fn())                       # compile
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - start)
    return min(times)


def cantilever(A, N, dt=1e-4, L=0.8):
    material = Material(**RUBBER)
    beam = Beam(material, CrossSection.square(0.01, material), gravity=(0.0, 0.0, -9.81))
    grid = Grid(N=N, A=A, dt=dt, ds=L / A)
    g0 = np.einsum("ij,ajk->aik", HORIZONTAL, from_strain(grid, [0, 0, 0, 0, 0, 1.0]))
    return beam, grid, jnp.asarray(g0)


def gradient_cost(repeat):
    beam, grid, g0 = cantilever(40, 20000)
    density, section = beam.lagrangian, beam.section
    tau = Cayley(se3)

    def height(E, G, dt, xi):
        params = section_params(section, E=E, G=G, rho=RUBBER["rho"], gravity=beam.gravity)
        g = Grid(N=grid.N, A=grid.A, dt=dt, ds=grid.ds)
        g1 = se3.compose(g0, tau.tau(dt * xi))
        out = msvi.time_flow(density.with_params(params), g, g0, g1, left=g0[0],
                             closed_form=True)
        return out.field[-1, -1, 2, 3]

    args = (RUBBER["E"], RUBBER["G"], grid.dt, jnp.zeros((grid.A + 1, 6)))
    programs = {
        "forward, XLA's defaults": jax.jit(height),
        "gradient, XLA's defaults": jax.jit(jax.grad(height, argnums=(0, 1, 2, 3))),
        "gradient, msvi.FAST_COMPILE": jax.jit(jax.grad(height, argnums=(0, 1, 2, 3)),
                                               compiler_options=msvi.FAST_COMPILE),
        # what the cotangents of the scalar constants (E, G, dt) cost: carried at the nodes
        # through the backward march and summed once (docs/design.md, "Measured cost")
        "d/d(initial velocities) only, FAST": jax.jit(jax.grad(height, argnums=3),
                                                      compiler_options=msvi.FAST_COMPILE),
    }
    times = {}
    for name, fn in programs.items():
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        print(f"  {name}: compiled and run once in {time.perf_counter() - start:.1f} s")
        times[name] = []
    for _ in range(repeat):             # alternated, so that a slow spell hits all alike
        for name, fn in programs.items():
            start = time.perf_counter()
            jax.block_until_ready(fn(*args))
            times[name].append(time.perf_counter() - start)
    t_f = min(times["forward, XLA's defaults"])
    print(f"2 s cantilever, 40 elements, 20000 steps, best of {repeat} (median in brackets); "
          f"the gradient with respect to (E, G, dt, initial velocities):")
    for name, t in times.items():
        print(f"  {name:36s} {min(t):.3f} s ({np.median(t):.3f} s), {min(t) / t_f:.2f} x "
              f"the forward flow")


def batch_cost(repeat, size):
    beam, grid, _ = cantilever(40, 2000)
    rng = np.random.default_rng(1)
    curvatures = 0.5 * rng.random(size)

    def start(kappa):
        eta = np.zeros((grid.A, 6))
        eta[:, 0], eta[:, 5] = kappa, 1.0
        return np.einsum("ij,ajk->aik", HORIZONTAL, from_strain(grid, eta))

    starts = jnp.asarray(np.stack([start(k) for k in curvatures]))

    def run(g0):
        return msvi.time_flow(beam.lagrangian, grid, g0, g0, left=g0[0],
                              closed_form=True).field[-1, -1]

    one = jax.jit(run)
    many = jax.jit(jax.vmap(run))
    t_seq = best(lambda: [one(g) for g in starts], repeat)
    t_vec = best(lambda: many(starts), repeat)
    print(f"{size} cantilevers, 40 elements, 2000 steps: {size} separate flows {t_seq:.3f} s, "
          f"one vmapped flow {t_vec:.3f} s, ratio {t_seq / t_vec:.2f}")


def batch_scaling(repeat, steps=500):
    """Where a batch can gain on one core: the time per step of one flow and of a vmapped
    batch, for a few element counts and batch sizes (the closed-form triangle march of
    :func:`batch_cost`). A batch saves the fixed cost of a step (the loop, the dispatch of its
    kernels), not the work per element; where one flow's step is mostly work per element, a
    batch of ``B`` flows costs about ``B`` flows."""
    for A in (5, 10, 40):
        beam, grid, _ = cantilever(A, steps)

        def start(kappa, grid=grid):
            eta = np.zeros((grid.A, 6))
            eta[:, 0], eta[:, 5] = kappa, 1.0
            return np.einsum("ij,ajk->aik", HORIZONTAL, from_strain(grid, eta))

        def run(g0, beam=beam, grid=grid):
            return msvi.time_flow(beam.lagrangian, grid, g0, g0, left=g0[0],
                                  closed_form=True).field[-1, -1]

        one, many = jax.jit(run), jax.jit(jax.vmap(run))
        for size in (8, 64):
            starts = jnp.asarray(np.stack([start(k) for k in
                                           0.5 * np.random.default_rng(1).random(size)]))
            t_one = best(lambda: one(starts[0]), repeat) / steps
            t_many = best(lambda: many(starts), repeat) / steps
            print(f"A = {A:3d}, batch {size:3d}: one flow {1e6 * t_one:6.2f} us/step, the "
                  f"batch {1e6 * t_many / size:6.2f} us/step per flow, ratio "
                  f"{size * t_one / t_many:.2f}")


def fit_time(started: float):
    """The identification in this fresh process: ``started`` is the clock before the imports."""
    from msvi.inverse import beam_parameters, least_squares

    imported = time.perf_counter()
    beam, grid, g0 = cantilever(20, 1000)
    xi = np.zeros((grid.A + 1, 6))
    xi[:, 2] = 20.0 * grid.positions / grid.L
    g1 = se3.compose(g0, Cayley(se3).tau(grid.dt * xi))

    def observe(g):
        tip = g[::10, -1]
        return jnp.stack([tip[:, :3, 3], tip[:, :3, 3] + 0.05 * tip[:, :3, 0]], axis=1)

    model = beam_parameters(beam, grid, g0, g1, left=g0[0], names=("E", "G"),
                            observe=observe, closed_form=True)
    ready = time.perf_counter()
    # the measurements: the model at the true constants (a forward march, compiled here)
    data = np.asarray(jax.jit(model)(jnp.array([RUBBER["E"], RUBBER["G"]])))
    measured = time.perf_counter()
    fit = least_squares(model, data, {"E": 1.3 * RUBBER["E"], "G": 0.7 * RUBBER["G"]})
    done = time.perf_counter()
    errors = {n: float(e / RUBBER[n] - 1) for n, e in zip(fit.names, fit.estimate, strict=True)}
    print(f"identification of E, G (20 elements, 1000 steps, start 30% off), a fresh process: "
          f"{done - started:.1f} s wall in all: imports {imported - started:.1f} s, the beam "
          f"and its model {ready - imported:.1f} s, the synthetic measurements "
          f"{measured - ready:.1f} s, the fit {done - measured:.1f} s (its compilation "
          f"included); {fit.evaluations} evaluations, relative errors {errors}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--fit-only", action="store_true")
    parser.add_argument("--gradient-only", action="store_true",
                        help="only the gradient of the 2 s cantilever against its forward flow")
    parser.add_argument("--batch-scaling", action="store_true",
                        help="only the time per step of one flow and of batches, A = 5, 10, 40")
    args = parser.parse_args()
    if args.fit_only:
        fit_time(STARTED)
        return
    if args.batch_scaling:
        batch_scaling(args.repeat)
        return
    gradient_cost(args.repeat)
    if args.gradient_only:
        return
    batch_cost(args.repeat, args.batch)
    subprocess.run([sys.executable, __file__, "--fit-only"], check=True)


if __name__ == "__main__":
    main()
