"""Tests of the OSM -> SUMO map pipeline (covert_sumo.sim.network)."""

from __future__ import annotations

import bz2
import gzip
import subprocess
import sys
from pathlib import Path

import pytest

from covert_sumo.errors import ConfigError, InputFileError, NetworkError
from covert_sumo.sim import network
from covert_sumo.sim.routes import KNOWN_ROUTES, parse_route

HELSINKI_OSM = network.NETWORKS_DIR / "Helsinki.osm.gz"
WEST_OAKLAND_OSM = network.NETWORKS_DIR / "West-Oakland.osm.gz"

NO_ROADS_OSM = """<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6">
  <node id="1" lat="60.1000" lon="24.9000" version="1"/>
  <node id="2" lat="60.1010" lon="24.9000" version="1"/>
  <way id="5" version="1"><nd ref="1"/><nd ref="2"/><tag k="highway" v="footway"/></way>
</osm>
"""


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Network cache shared by all sim test modules of the session."""
    return tmp_path_factory.getbasetemp() / "network-cache"


@pytest.fixture(scope="session")
def helsinki_net_path(shared_cache: Path) -> Path:
    """Helsinki network, built once per session."""
    return network.build_network(HELSINKI_OSM, cache_dir=shared_cache)


@pytest.fixture(scope="session")
def west_oakland_net_path(shared_cache: Path) -> Path:
    """West-Oakland network, built once per session."""
    return network.build_network(WEST_OAKLAND_OSM, cache_dir=shared_cache)


def _edge_ids(net_path: Path) -> set[str]:
    return {edge.getID() for edge in network.load_network(net_path).getEdges(withInternal=False)}


@pytest.mark.parametrize(("path_fixture", "route", "n_edges"), [
    ("helsinki_net_path", "helsinki-1", 387),
    ("west_oakland_net_path", "west-oakland-1", 52),
])
def test_shipped_extract_builds_with_readme_edges(request: pytest.FixtureRequest, path_fixture: str,
                                                   route: str, n_edges: int) -> None:
    net_path = request.getfixturevalue(path_fixture)
    net = network.load_network(net_path)
    assert net_path.name.endswith(".net.xml")
    assert net.hasGeoProj()
    assert len(net.getEdges(withInternal=False)) == n_edges
    assert set(KNOWN_ROUTES[route]) <= _edge_ids(net_path)
    assert parse_route(net, list(KNOWN_ROUTES[route])) == list(KNOWN_ROUTES[route])


def test_cache_hit_does_not_rerun_netconvert(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = network.build_network(WEST_OAKLAND_OSM, cache_dir=tmp_path)
    mtime_ns = first.stat().st_mtime_ns

    def fail(*args: object, **kwargs: object) -> None:
        raise AssertionError("netconvert must not run on a cache hit")

    monkeypatch.setattr(subprocess, "run", fail)
    assert network.build_network(WEST_OAKLAND_OSM, cache_dir=tmp_path) == first
    assert first.stat().st_mtime_ns == mtime_ns
    assert sorted(p.name for p in tmp_path.iterdir()) == [first.name]


def test_cache_key_depends_on_content(tmp_path: Path) -> None:
    plain = tmp_path / "West-Oakland.osm"
    plain.write_bytes(gzip.decompress(WEST_OAKLAND_OSM.read_bytes()))
    from_gz = network.build_network(WEST_OAKLAND_OSM, cache_dir=tmp_path / "cache")
    from_plain = network.build_network(plain, cache_dir=tmp_path / "cache")
    assert from_gz != from_plain
    assert _edge_ids(from_gz) == _edge_ids(from_plain)


def test_bz2_input(tmp_path: Path, west_oakland_net_path: Path) -> None:
    source = tmp_path / "West-Oakland.osm.bz2"
    source.write_bytes(bz2.compress(gzip.decompress(WEST_OAKLAND_OSM.read_bytes())))
    built = network.build_network(source, cache_dir=tmp_path / "cache")
    assert _edge_ids(built) == _edge_ids(west_oakland_net_path)


def test_default_cache_dir_falls_back_to_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert network.default_cache_dir() == network.NETWORKS_DIR / ".cache"
    monkeypatch.setattr(network.os, "access", lambda path, mode: False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert network.default_cache_dir() == tmp_path / ".cache" / "covert_sumo"


@pytest.mark.parametrize(("name", "content", "message"), [
    ("random.osm.gz", b"this is not gzip data at all", "corrupt gzip"),
    ("truncated.osm.gz", WEST_OAKLAND_OSM.read_bytes()[:6000], "corrupt gzip"),
    ("random.osm.bz2", b"BZh9 not really bzip2", "corrupt bz2"),
    ("page.osm", b"<html><body>not a map</body></html>", "<html>"),
    ("binary.osm", WEST_OAKLAND_OSM.read_bytes(), "not XML"),
    ("empty.osm", b"", "not XML"),
    ("page.osm.gz", gzip.compress(b"<?xml version='1.0'?><net/>", mtime=0), "<net>"),
    ("map.txt", b"<osm/>", "unsupported map file type"),
])
def test_bad_input_raises_input_file_error(tmp_path: Path, name: str, content: bytes, message: str) -> None:
    source = tmp_path / name
    source.write_bytes(content)
    cache = tmp_path / "cache"
    with pytest.raises(InputFileError, match=message) as info:
        network.build_network(source, cache_dir=cache)
    assert name in str(info.value) and "\n" not in str(info.value)
    assert not cache.exists() or not any(cache.iterdir())


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="nowhere.osm.gz: OSM file not found"):
        network.build_network(tmp_path / "nowhere.osm.gz", cache_dir=tmp_path)


def test_cache_dir_must_be_a_directory(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ConfigError, match="network cache .*file: cannot create it"):
        network.build_network(WEST_OAKLAND_OSM, cache_dir=blocker)


def test_pbf_without_osmium_names_the_extra(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    source = tmp_path / "city.osm.pbf"
    source.write_bytes(b"\x00\x00\x00\x0dOSMHeader")
    monkeypatch.setitem(sys.modules, "osmium", None)
    with pytest.raises(InputFileError, match=r"pip install covert_sumo\[pbf\]"):
        network.build_network(source, cache_dir=tmp_path / "cache")


def test_pbf_gives_the_same_network_as_its_xml(tmp_path: Path) -> None:
    """A .osm.pbf (written here by osmium from the shipped .osm.gz) builds the same roads as the XML."""
    osmium = pytest.importorskip("osmium")
    import gzip
    import shutil

    xml = tmp_path / "wo.osm"
    with gzip.open(WEST_OAKLAND_OSM, "rb") as src, xml.open("wb") as dst:
        shutil.copyfileobj(src, dst)
    pbf = tmp_path / "wo.osm.pbf"
    writer = osmium.SimpleWriter(str(pbf))
    try:
        for obj in osmium.FileProcessor(str(xml)):
            writer.add(obj)
    finally:
        writer.close()
    assert pbf.read_bytes()[4:15] == b"\n\tOSMHeader"  # a real PBF blob header, not XML
    from_pbf = network.load_network(network.build_network(pbf, cache_dir=tmp_path / "cache"))
    from_xml = network.load_network(network.build_network(WEST_OAKLAND_OSM, cache_dir=tmp_path / "cache"))

    def roads(net):
        return sorted((e.getID(), round(e.getLength(), 2)) for e in net.getEdges(withInternal=False))

    assert roads(from_pbf) == roads(from_xml) and len(roads(from_xml)) > 50


def test_no_drivable_roads_raises_network_error(tmp_path: Path) -> None:
    source = tmp_path / "footpath.osm"
    source.write_text(NO_ROADS_OSM, encoding="utf-8")
    cache = tmp_path / "cache"
    with pytest.raises(NetworkError, match="footpath.osm: no drivable roads"):
        network.build_network(source, cache_dir=cache)
    assert list(cache.iterdir()) == []


def test_load_network_errors(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match="not found"):
        network.load_network(tmp_path / "missing.net.xml")
    not_net = tmp_path / "map.net.xml"
    not_net.write_text(NO_ROADS_OSM, encoding="utf-8")
    with pytest.raises(InputFileError, match="<osm>, not <net>"):
        network.load_network(not_net)
    garbage = tmp_path / "garbage.net.xml"
    garbage.write_bytes(b"\x00\x01 not xml")
    with pytest.raises(InputFileError, match="not XML"):
        network.load_network(garbage)


def test_load_network_includes_internal_edges(west_oakland_net_path: Path) -> None:
    net = network.load_network(west_oakland_net_path)
    assert any(edge.getFunction() == "internal" for edge in net.getEdges(withInternal=True))


def test_resolve_network(tmp_path: Path, west_oakland_net_path: Path) -> None:
    assert network.resolve_network(net=west_oakland_net_path) == west_oakland_net_path
    assert network.resolve_network(osm=WEST_OAKLAND_OSM, cache_dir=west_oakland_net_path.parent) \
        == west_oakland_net_path
    with pytest.raises(ConfigError, match="exactly one"):
        network.resolve_network()
    with pytest.raises(ConfigError, match="exactly one"):
        network.resolve_network(osm=WEST_OAKLAND_OSM, net=west_oakland_net_path)
    with pytest.raises(InputFileError, match="not found"):
        network.resolve_network(net=tmp_path / "missing.net.xml")


def test_netconvert_env_uses_wheel_sumo() -> None:
    env = network.netconvert_env()
    assert env["SUMO_HOME"] == str(network.SUMO_HOME)
    assert env["PROJ_LIB"] == str(network.SUMO_HOME / "data" / "proj")
    assert network.NETCONVERT.is_file()
