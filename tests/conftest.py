"""Test session set-up: float64 (importing msvi).

No persistent compilation cache: with one (JAX's, in a folder of the run), the XLA CPU
executable serializer that writes it (``executable.serialize()`` in
``compilation_cache.put_executable_and_time``) aborted or crashed a test worker with a
segmentation fault in three of about ten full runs of the suite, each time while writing a
different program (a gradient march, a user's closed-form triangle step, the trapezoidal
beam step with both ends prescribed). Programs are still compiled once per worker process
and reused by its later tests (the marches take their constants as data); the files that
share programs are run on one worker (below).
"""

import msvi  # noqa: F401  (enables float64 before any test builds arrays)


# -- the work units of the two test workers ------------------------------------------------
#
# The suite runs with ``--dist loadgroup``: every test is put in the xdist group of its file,
# so that a file runs whole on one worker (its module fixtures built once), except the files
# named below, which share a group: their tests compile the same programs (the same density,
# grid and march), and on one worker a program compiled for one file is found in that
# worker's compilation cache by the others. The scheduler hands the groups out largest
# (in number of tests) first, as the workers become free.

import pytest

SHARED_GROUPS = {
    # the beam of Sec. 5 on triangles: the seed's example (steel, its grid and end motion,
    # marched in space) and the closed-form step of the scenarios' cantilever
    "beam": ("tests/beam/test_beam.py", "tests/beam/test_cayley_step.py",
             "tests/cli/test_cli.py"),
    # the beam on midpoint rectangle cells: the banded level solve of the free beam and of
    # the steel cantilever
    "beam-midpoint": ("tests/lie_rectangle/test_beam_rectangle.py",
                      "tests/lie_rectangle/test_midpoint_solve.py",
                      "tests/lie_rectangle/test_midpoint_strain_rounding.py"),
    # the Lie time march of the small cantilever (6 elements, 90 steps, clamped, chunks of
    # 16): resumed from its states, and keeping every s-th level
    "lie-cantilever": ("tests/lie/test_lie_resume.py", "tests/lie/test_save_every.py"),
    # runs of the command line: configurations, outputs, figures and checkpoints
    "cli": ("tests/cli/test_config.py", "tests/cli/test_progress.py",
            "tests/cli/test_rectangle_run.py", "tests/cli/test_resume.py",
            "tests/cli/test_stability_cli.py"),
    # the scalar fields on triangles: the solvers of the top-level tests
    "scalar": ("tests/test_equations.py", "tests/test_grid.py", "tests/test_lagrangian.py",
               "tests/test_small_solve.py", "tests/test_space_stepping.py",
               "tests/test_spacetime.py", "tests/test_time_stepping.py"),
}
_GROUP_OF = {path: name for name, paths in SHARED_GROUPS.items() for path in paths}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            try:
                path = item.path.relative_to(config.rootpath).as_posix()
            except ValueError:          # a test file outside the project
                path = str(item.path)
            item.add_marker(pytest.mark.xdist_group(_GROUP_OF.get(path, path)))
