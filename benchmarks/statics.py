"""Static solve benchmark: the steel cantilever under a dead tip force.

    python benchmarks/statics.py [--repeat 3] [--A 80] [--load 5] [--steps 1 2 4]

Prints, for each number of load steps ``K``, the wall time of
:func:`msvi.models.beam.statics.cantilever_equilibrium` after its compilation (best of
``--repeat``), the first call (compilation included), the Newton iterations of each load
step and the tip deflection (compared with the inextensible elastica in
``tests/beam/test_statics.py``). The beam: steel, 1 cm square, ``L = 0.8 m``, clamped
along ``z``, the force ``FL²/EI = --load`` along ``x``.
"""

from __future__ import annotations

import argparse
import time

from msvi.models.beam import Beam, CrossSection, Material, cantilever_equilibrium


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--A", type=int, default=80)
    parser.add_argument("--load", type=float, default=5.0)
    parser.add_argument("--steps", type=int, nargs="+", default=[1, 2, 4])
    args = parser.parse_args()
    steel = Material.steel()
    section = CrossSection.square(0.01, nu=steel.nu)
    beam = Beam(steel, section)
    L = 0.8
    force = (args.load * steel.E * section.I1 / L ** 2, 0.0, 0.0)
    print(f"steel cantilever, L = {L} m, 1 cm square, A = {args.A}, FL^2/EI = {args.load}")
    print(f"{'load steps':>10} {'first call [s]':>15} {'after compilation [s]':>22} "
          f"{'iterations':>14} {'tip x/L':>10}")
    for steps in args.steps:
        def solve(steps=steps):
            return cantilever_equilibrium(beam, args.A, L / args.A, tip_force=force,
                                          load_steps=steps)

        start = time.perf_counter()
        sol = solve()
        first = time.perf_counter() - start
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            sol = solve()
            times.append(time.perf_counter() - start)
        print(f"{steps:>10} {first:>15.3f} {min(times):>22.3f} "
              f"{str(sol.iterations.tolist()):>14} {sol.tip[0] / L:>10.6f}")


if __name__ == "__main__":
    main()
