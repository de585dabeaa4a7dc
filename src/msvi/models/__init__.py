"""Built-in models: each a discrete Lagrangian density with its exact solutions."""

from .klein_gordon import klein_gordon, klein_gordon_energy, plane_wave
from .sine_gordon import breather, kink, sine_gordon, sine_gordon_energy
from .wave import dalembert, on_grid, wave, wave_energy

__all__ = [
    "breather",
    "dalembert",
    "kink",
    "klein_gordon",
    "klein_gordon_energy",
    "on_grid",
    "plane_wave",
    "sine_gordon",
    "sine_gordon_energy",
    "wave",
    "wave_energy",
]
from .elastic_string import elastic_string, helix  # noqa: E402

__all__ += ["elastic_string", "helix"]
