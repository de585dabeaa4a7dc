"""The structures the paper proves (Secs. 3.1.2-3.3), computed for any discrete density:
Cartan forms and the multisymplectic form formula, Legendre transforms, momentum maps and the
Noether theorems, and the time and space evolutions with their symplectic forms."""

from .cartan import (cartan_one_forms, cartan_two_forms, exterior_derivative_of_density,
                     multisymplectic_form_formula)
from .evolution import (space_del_residual, space_lagrangian, space_momentum_change,
                        space_momentum_maps, space_one_forms, space_symplectic_form,
                        symplecticity_defect, time_del_residual, time_lagrangian,
                        time_momentum_change, time_momentum_maps, time_one_forms,
                        time_symplectic_form)
from .legendre import legendre_transforms
from .momentum import (Symmetry, local_noether, momentum_maps, noether_rectangle, rotations,
                       translations)

__all__ = [
    "Symmetry",
    "cartan_one_forms",
    "cartan_two_forms",
    "exterior_derivative_of_density",
    "legendre_transforms",
    "local_noether",
    "momentum_maps",
    "multisymplectic_form_formula",
    "noether_rectangle",
    "rotations",
    "space_del_residual",
    "space_lagrangian",
    "space_momentum_change",
    "space_momentum_maps",
    "space_one_forms",
    "space_symplectic_form",
    "symplecticity_defect",
    "time_del_residual",
    "time_lagrangian",
    "time_momentum_change",
    "time_momentum_maps",
    "time_one_forms",
    "time_symplectic_form",
    "translations",
]
