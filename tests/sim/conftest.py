"""Shared fixtures of the SUMO-layer tests: small synthetic networks, built once per session."""

from pathlib import Path

import pytest

from covert_sumo.sim import synthetic


@pytest.fixture(scope="session")
def nets(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, list[str]]]:
    """Straight road, T junction and a four-way junction with a traffic light: (net path, route)."""
    base = tmp_path_factory.mktemp("sim-nets")
    return {"straight": synthetic.straight_road(base / "straight", 300.0),
            "t": synthetic.t_intersection(base / "t"),
            "tls": synthetic.four_way(base / "tls", traffic_light=True)}
