"""The maps of docs/stability.md (used by ``studies/stability_maps.py`` and the slow tests).

* :func:`wave_map`: wave equation, ``c = 1``, ``N = A = 40`` (39 steps over 41 transverse
  nodes), natural sides, time and space stepping, ``c Δt/Δs`` from 0.6 to 1.65; 200 cells.
* :func:`sine_gordon_map`: sine-Gordon about the vacuum ``φ = 0``, ``N = A = 40``; 128 cells.
* :func:`beam_map`: the seed's beam (``L = 0.8`` m, 1 cm square section, natural conditions at
  ``j = 0, N``, ``N = 24`` time intervals), space stepping, steel and rubber, ``Δt`` from 1 ms
  to 3 s, ``Δs`` from 5 mm to 8 cm (``A = L/Δs``); 216 cells.
* :func:`rectangle_map`: wave equation, ``c = 1``, ``N = A = 40``, natural sides, on rectangle
  cells (the trapezoidal rule and the midpoint rule, i.e. the box scheme), one map per
  marching direction (``"box-time"``, ``"box-space"``), ``c Δt/Δs`` from 0.21 to 5; 90 cells
  each.
"""

from __future__ import annotations

import numpy as np

from .problems import Problem
from .sweep import MapSpec

__all__ = ["wave_map", "sine_gordon_map", "beam_map", "rectangle_map", "MAPS"]


def wave_map() -> MapSpec:
    base = Problem("wave", "time", dt=0.05, ds=0.05, N=40, A=40, c=1.0)
    return MapSpec(base, tuple(np.geomspace(0.036, 0.066, 10)),
                   tuple(np.geomspace(0.04, 0.06, 10)), param="direction",
                   values=("time", "space"), name="wave")


def sine_gordon_map() -> MapSpec:
    base = Problem("sine-gordon", "time", dt=0.1, ds=0.1, N=40, A=40)
    return MapSpec(base, tuple(np.geomspace(0.05, 0.2, 8)), tuple(np.geomspace(0.05, 0.2, 8)),
                   param="direction", values=("time", "space"), name="sine-gordon")


def beam_map() -> MapSpec:
    base = Problem("beam", "space", dt=0.04, ds=0.02, N=24, A=40, material="steel")
    return MapSpec(base, tuple(np.geomspace(1e-3, 3.0, 12)), tuple(np.geomspace(0.005, 0.08, 9)),
                   param="material", values=("steel", "rubber"), length=0.8, name="beam")


def rectangle_map(direction: str = "time") -> MapSpec:
    base = Problem("wave", direction, dt=0.05, ds=0.05, N=40, A=40, c=1.0)
    return MapSpec(base, tuple(np.geomspace(0.0125, 0.2, 9)), tuple(np.geomspace(0.04, 0.06, 5)),
                   param="quadrature", values=("trapezoidal", "midpoint"),
                   name=f"box-{direction}")


MAPS = {"wave": wave_map, "sine-gordon": sine_gordon_map, "beam": beam_map,
        "box-time": lambda: rectangle_map("time"), "box-space": lambda: rectangle_map("space")}
