"""Tests of covert_sumo.sim.fetch through osmnx's own HTTP response cache.

No osmnx function is replaced: the cache is primed with the answers the servers would give,
made from the shipped extract networks/West-Oakland.osm.gz (see tests/sim/osm_cache.py).
Every test runs offline (HTTP(S)_PROXY at a closed local port): a cache hit proves the key is
right, and a miss shows the offline error.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from covert_sumo.errors import ConfigError, NetworkError
from covert_sumo.sim import fetch
from covert_sumo.sim.network import build_network, load_network

from .osm_cache import BBOX, PLACE, offline, prime_bbox, prime_place  # noqa: F401 (offline: autouse fixture)


def _check_extract(out: Path, tmp_path: Path) -> dict[str, Any]:
    root = ET.parse(out).getroot()
    assert root.tag == "osm" and root.findall("way") and root.findall("node")
    assert all(w.find("tag[@k='highway']") is not None for w in root.findall("way"))
    lats = [float(n.get("lat")) for n in root.findall("node")]
    assert min(lats) > 37.80 and max(lats) < 37.82
    record = json.loads(fetch.source_path(out).read_text(encoding="utf-8"))
    assert record["attribution"] == "© OpenStreetMap contributors, ODbL 1.0"
    assert record["osmnx_version"] and record["time_utc"] and record["from_cache"] is True
    assert record["ways"] == len(root.findall("way"))
    assert record["sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    net = load_network(build_network(out, cache_dir=tmp_path / "net-cache"))
    assert sum(1 for e in net.getEdges(withInternal=False) if e.allows("passenger")) >= 20
    return record


def test_fetch_bbox_from_the_osmnx_cache(tmp_path) -> None:
    cache = tmp_path / "osmnx"
    prime_bbox(cache, BBOX)
    started = time.perf_counter()
    out = fetch.fetch_osm(bbox=",".join(map(str, BBOX)), out_path=tmp_path / "wo.osm", cache_dir=cache)
    assert time.perf_counter() - started < 20.0
    assert out == tmp_path / "wo.osm"
    record = _check_extract(out, tmp_path)
    assert record["query"] == {"bbox_wsen": list(BBOX)} and "nominatim" not in record["endpoints"]
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == ["wo.osm", "wo.osm.source.json"]


def test_the_same_area_fetched_twice_gives_the_same_bytes(tmp_path) -> None:
    """No write time, sorted attributes: the content-keyed network cache builds one network per area."""
    cache = tmp_path / "osmnx"
    prime_bbox(cache, BBOX)
    first = fetch.fetch_osm(bbox=BBOX, out_path=tmp_path / "a.osm", cache_dir=cache)
    first_gz = fetch.fetch_osm(bbox=BBOX, out_path=tmp_path / "a.osm.gz", cache_dir=cache)
    time.sleep(1.1)  # osmnx stamps elements, and gzip its header, with the write time to the second
    second = fetch.fetch_osm(bbox=BBOX, out_path=tmp_path / "b.osm", cache_dir=cache)
    second_gz = fetch.fetch_osm(bbox=BBOX, out_path=tmp_path / "b.osm.gz", cache_dir=cache)
    assert first.read_bytes() == second.read_bytes()
    assert first_gz.read_bytes() == second_gz.read_bytes()
    root = ET.parse(first).getroot()
    assert all("timestamp" not in e.attrib and list(e.attrib) == sorted(e.attrib) for e in root.iter())


def test_fetch_place_from_the_osmnx_cache(tmp_path) -> None:
    cache = tmp_path / "osmnx"
    prime_place(cache, PLACE, BBOX)
    out = fetch.fetch_osm(place=PLACE, out_path=tmp_path / "place" / "west-oakland.osm.gz", cache_dir=cache)
    assert out.read_bytes()[:2] == b"\x1f\x8b"
    with gzip.open(out, "rb") as stream, (tmp_path / "plain.osm").open("wb") as plain:
        plain.write(stream.read())
    record = json.loads(fetch.source_path(out).read_text(encoding="utf-8"))
    assert record["query"] == {"place": PLACE} and record["endpoints"]["nominatim"]
    assert record["sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    assert load_network(build_network(out, cache_dir=tmp_path / "net-cache")).getEdges()


@pytest.mark.parametrize("query", [{"bbox": BBOX}, {"place": "Kotka, Finland"}])
def test_offline_without_cache_fails_at_once(tmp_path, query) -> None:
    started = time.perf_counter()
    with pytest.raises(fetch.OsmFetchError) as info:
        fetch.fetch_osm(**query, out_path=tmp_path / "x.osm", cache_dir=tmp_path / "empty-cache")
    elapsed = time.perf_counter() - started
    assert elapsed < 5.0  # (the place query includes osmnx's fixed 1 s Nominatim pause)
    message = str(info.value)
    assert "\n" not in message and "network access" in message and "--osm" in message
    assert isinstance(info.value, NetworkError)
    assert not (tmp_path / "x.osm").exists() and not fetch.source_path(tmp_path / "x.osm").exists()


def test_fetch_command(tmp_path, capsys) -> None:
    import argparse

    cache = tmp_path / "osmnx"
    prime_bbox(cache, BBOX)
    parser = argparse.ArgumentParser()
    fetch.add_fetch_arguments(parser)
    args = parser.parse_args(["--bbox=" + ",".join(map(str, BBOX)), "--out", str(tmp_path / "cli.osm"),
                              "--cache-dir", str(cache), "--no-build"])
    assert fetch.fetch_command(args) == 0
    text = capsys.readouterr().out
    assert "from the osmnx cache" in text and "cli.osm.source.json" in text and "OpenStreetMap contributors" in text
    with pytest.raises(SystemExit):
        parser.parse_args(["--bbox=1,2,3,4", "--place", "Kotka"])


def test_fetch_arguments_are_checked(tmp_path) -> None:
    for kwargs in ({}, {"place": "Kotka", "bbox": BBOX}, {"bbox": "1,2,3"}, {"bbox": "10,60,9,61"},
                   {"bbox": "24,60,27,61"}, {"bbox": (0, 0, "x", 1)}, {"place": "  "},
                   {"bbox": BBOX, "out_path": tmp_path / "x.net.xml"}):
        with pytest.raises(ConfigError):
            fetch.fetch_osm(**{"out_path": tmp_path / "x.osm", **kwargs})
    assert fetch.parse_bbox("26.90,60.45,26.97,60.48") == (26.90, 60.45, 26.97, 60.48)
    assert fetch.default_out_path("Kotka, Finland") == Path("Kotka-Finland.osm")


def test_osmnx_settings_are_restored(tmp_path) -> None:
    import osmnx as ox

    before = (ox.settings.cache_folder, ox.settings.requests_timeout, ox.settings.all_oneway,
              ox.settings.overpass_rate_limit, list(ox.settings.useful_tags_way))
    with fetch.osmnx_settings(tmp_path, online=False):
        assert ox.settings.all_oneway and not ox.settings.overpass_rate_limit
        assert ox.settings.requests_timeout == (fetch.CONNECT_TIMEOUT_S, fetch.READ_TIMEOUT_S)
    assert before == (ox.settings.cache_folder, ox.settings.requests_timeout, ox.settings.all_oneway,
                      ox.settings.overpass_rate_limit, list(ox.settings.useful_tags_way))
