"""Suite-wide options: ``--runslow`` enables the long soak tests marked ``slow``; xdist workers share the cores."""

import os

# isort: off
import covert_sumo  # noqa: F401  (first: it turns numpy's AVX-512 paths off before numba imports numpy)

# isort: on
import numba
import pytest


def pytest_configure(config: pytest.Config) -> None:
    """Each of the xdist workers runs the DP stages on its share of numba's threads (one per core), not on all."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    numba.set_num_threads(max(numba.config.NUMBA_NUM_THREADS // workers, 1))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", help="also run the long soak tests marked slow")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="long soak run: pass --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
