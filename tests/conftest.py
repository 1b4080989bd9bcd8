"""Suite-wide options: ``--runslow`` enables the long soak tests marked ``slow``."""

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", help="also run the long soak tests marked slow")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="long soak run: pass --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
