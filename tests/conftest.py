"""Test session set-up: float64 (importing msvi), and a persistent compilation cache.

The compiled XLA programs of the session are kept in a temporary folder created once per run
(by the main process; the xdist workers and the command-line subprocesses of the tests inherit
its path through the environment), so that a program compiled once is not compiled again by a
later test, a subprocess or the test that started it. Each worker process writes to a folder
of its own (with the subprocesses it starts), so that no two processes of the run race on one
cache entry; a folder the run created is removed at its end.
"""

import atexit
import os
import shutil
import tempfile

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
