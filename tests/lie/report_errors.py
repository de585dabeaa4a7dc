"""Run the msvi.lie test suite and print the largest relative error seen per property.

    cd /work/main && .venv/bin/python tests/lie/report_errors.py

Each number is ``max |actual - expected| / scale`` over all examples hypothesis ran (see
lie_testing.check); the tests require <= 1e-13, and <= 1e-14 for ``|omega| <= 1e-8``.
"""

import sys
from pathlib import Path

import pytest

if __name__ == "__main__":
    code = pytest.main([str(Path(__file__).parent), "-q", "-p", "no:cacheprovider"])
    sys.path.insert(0, str(Path(__file__).parent))
    import lie_testing  # the module the tests recorded into (already in sys.modules)

    width = max(map(len, lie_testing.RECORD))
    print(f"\n{'property':<{width}}  max relative error")
    for name in sorted(lie_testing.RECORD):
        print(f"{name:<{width}}  {lie_testing.RECORD[name]:.2e}")
    sys.exit(code)
