"""Test session set-up: float64 (importing msvi), a persistent compilation cache, and the
compiled programs released between the work units of a worker.

The compiled XLA programs of the session are kept in a temporary folder created once per run
(by the main process; the xdist workers and the command-line subprocesses of the tests inherit
its path through the environment), so that a program compiled once is not compiled again by a
later test, a subprocess or the test that started it. Each worker process writes to a folder
of its own (with the subprocesses it starts), so that no two processes of the run race on one
cache entry; a folder the run created is removed at its end.

Every XLA CPU executable keeps its code in memory mappings of its own (about 4000 for the
programs of one beam test file), and a process may hold only ``vm.max_map_count`` (65530
here) of them: a worker that kept every program of its share of the suite ran out of
mappings late in the run, and LLVM's allocation failed inside a compilation or a cache write
(a segmentation fault of the worker). The programs of a work unit (a file, or the files of a
shared group below) are therefore released when the worker moves on to another
(``jax.clear_caches()``, 4500 mappings back to 700); a program needed again later is read
back from the persistent cache.

The session compiles with less optimization effort than XLA's defaults (:data:`TEST_XLA_FLAGS`,
added to ``XLA_FLAGS`` before JAX is imported, and inherited by the subprocesses): the
classic CPU emitters in place of the fusion emitters, and LLVM's optimization level 0. The
programs compute the same operations (no fast-math is enabled), possibly rounded in another
order; the tests assert round-off bounds, not the bits of one compiler, and those that
compare bit for bit compare two programs of one session. The Lie triangle tests
(``tests/lie_dcel/test_lie_dcel.py``) then run in 27.1 s against 58.4 s (37.8 s with the
classic emitters alone). The compiled code is slower, and a long march is run in a
subprocess of its own at XLA's defaults (the fixture ``default_compiler_environment``): the
README's main job runs in 35 s there, in 162 s at level 0. ``MSVI_TEST_XLA_FLAGS=default``
keeps XLA's defaults for the whole session.
"""

import atexit
import os
import shutil
import tempfile

#: the compile effort of the test session (module docstring)
TEST_XLA_FLAGS = ("--xla_cpu_use_fusion_emitters=false", "--xla_backend_optimization_level=0")

if os.environ.get("MSVI_TEST_XLA_FLAGS") != "default":
    _given = os.environ.get("XLA_FLAGS", "").split()
    _names = {flag.split("=")[0] for flag in _given}
    os.environ["XLA_FLAGS"] = " ".join(
        _given + [flag for flag in TEST_XLA_FLAGS if flag.split("=")[0] not in _names])

_RUN_CACHE = "MSVI_TEST_COMPILATION_CACHE"

if _RUN_CACHE not in os.environ:
    _folder = tempfile.mkdtemp(prefix="msvi-jax-cache-")
    os.environ[_RUN_CACHE] = _folder
    atexit.register(shutil.rmtree, _folder, ignore_errors=True)

_OWN = "MSVI_TEST_OWN_COMPILATION_CACHE"   # set where the folder is the run's, not the user's

if "JAX_COMPILATION_CACHE_DIR" not in os.environ or os.environ.get(_OWN) == "1":
    os.environ[_OWN] = "1"
    os.environ["JAX_COMPILATION_CACHE_DIR"] = os.path.join(
        os.environ[_RUN_CACHE], os.environ.get("PYTEST_XDIST_WORKER", "main"))
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "-1")

import jax  # noqa: E402

jax.config.update("jax_compilation_cache_dir", os.environ["JAX_COMPILATION_CACHE_DIR"])
jax.config.update("jax_persistent_cache_min_compile_time_secs",
                  float(os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"]))
jax.config.update("jax_persistent_cache_min_entry_size_bytes",
                  int(os.environ["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"]))

import msvi  # noqa: E402, F401  (enables float64 before any test builds arrays)


# -- the work units of the two test workers ------------------------------------------------
#
# The suite runs with ``--dist loadgroup``: every test is put in the xdist group of its file,
# so that a file runs whole on one worker (its module fixtures built once), except the files
# named below, which share a group: their tests compile the same programs (the same density,
# grid and march), and on one worker a program compiled for one file is found in that
# worker's compilation cache by the others. The scheduler hands the groups out largest
# (in number of tests) first, as the workers become free.

import gc  # noqa: E402

import pytest  # noqa: E402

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


def _group(item) -> str | None:
    marker = item.get_closest_marker("xdist_group")
    return marker.args[0] if marker and marker.args else None


@pytest.fixture(scope="session")
def default_compiler_environment() -> dict:
    """The environment of a subprocess that compiles with XLA's default optimization (the
    session's :data:`TEST_XLA_FLAGS` left out of ``XLA_FLAGS``): for a march whose run time,
    not its compilation, is what a test waits for."""
    env = dict(os.environ)
    env["XLA_FLAGS"] = " ".join(flag for flag in env.get("XLA_FLAGS", "").split()
                                if flag not in TEST_XLA_FLAGS)
    env["MSVI_TEST_XLA_FLAGS"] = "default"
    return env


def pytest_runtest_teardown(item, nextitem):
    """Release the compiled programs at the end of a work unit (module docstring)."""
    if nextitem is None or _group(nextitem) != _group(item):
        jax.clear_caches()
        gc.collect()
