"""What space stepping does with the seed's Sec. 5 data, for several materials and for the
seed's end motion with its non-rigid part scaled by a deviation factor.

    python studies/seed_beam.py [--deviations 0 0.01 0.1 0.3 1] [--scenarios seed-beam-literal ...]

For every run it prints whether the march completed, the node and residual where it failed,
the largest strains reached (on what was computed), the largest relative rotation between
neighbouring sections ``θ`` in degrees (the Cayley map needs it below 180), the drift of ``J_N``
along ``a`` and the covariant Noether quantity over the computed grid.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from msvi import NewtonError
from msvi.grid import TRIANGLE
from msvi.lie import lie_momentum_maps, lie_space_stepping, strains
from msvi.models.beam import Beam, CrossSection, Material, momentum_maps, seed_end_motion
from msvi.models.beam.scenarios import SCENARIOS
from msvi.structure.momentum import rectangle_sum

MATERIALS = [Material.steel(), Material.aluminium(), Material.polyethylene(), Material.rubber()]


def measure(beam, grid, g):
    eta = np.asarray(strains(beam.lagrangian, grid, g))
    JL, JN, sl, sn = momentum_maps(beam, grid, g)
    value, scale = rectangle_sum(lie_momentum_maps(beam.lagrangian, grid, g), TRIANGLE, grid)
    return {
        "curvature": np.abs(eta[..., :3]).max(),
        # the Cayley coordinates of a rotation by θ have norm 2 tan(θ/2)
        "rotation": np.degrees(2 * np.arctan(grid.ds * np.linalg.norm(eta[..., :3], axis=-1).max() / 2)),
        "shear": np.abs(eta[..., 3:5]).max(),
        "axial": np.abs(eta[..., 5] - 1).max(),
        "J_N drift": np.abs(JN - JN[0]).max() / np.abs(sn).max(),
        "Noether": np.abs(np.asarray(value)).max() / np.abs(np.asarray(scale)).max(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--deviations", type=float, nargs="+", default=[0.0, 0.01, 0.1, 0.3, 1.0])
    parser.add_argument("--scenarios", nargs="+",
                        default=["seed-beam-literal", "seed-fig8-L3", "seed-fig8-L6"])
    args = parser.parse_args()
    print(f"{'scenario':14s} {'material':13s} {'dev':>5s} {'result':24s} {'|Ω|max':>8s} "
          f"{'θ deg':>6s} {'|Γ12|':>6s} {'|Γ3-1|':>7s} {'J_N drift':>9s} {'Noether':>8s}")
    for name in args.scenarios:
        grid = SCENARIOS[name].grid
        for material in MATERIALS:
            beam = Beam(material, CrossSection.square(0.01, material))
            for dev in args.deviations:
                g0, g1 = seed_end_motion(grid, dev)
                start = time.perf_counter()
                try:
                    sol = lie_space_stepping(beam.lagrangian, grid, g0, g1)
                    g, result = sol.phi, "completed"
                except NewtonError as err:
                    g = err.phi
                    result = f"fails at {err.node} r={err.residual:.1e}"
                done = dataclasses.replace(grid, A=max(g.shape[1] - 1, 2))
                if g.shape[1] - 1 < 2:
                    print(f"{name:14s} {material.name:13s} {dev:5.2f} {result:24s}")
                    continue
                m = measure(beam, done, g[:, : done.A + 1])
                print(f"{name:14s} {material.name:13s} {dev:5.2f} {result:24s} "
                      f"{m['curvature']:8.2f} {m['rotation']:6.1f} {m['shear']:6.2f} "
                      f"{m['axial']:7.3f} {m['J_N drift']:9.1e} {m['Noether']:8.1e}"
                      f"   ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
