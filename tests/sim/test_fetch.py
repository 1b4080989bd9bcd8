"""Tests of covert_sumo.sim.fetch through osmnx's own HTTP response cache.

No osmnx function is replaced. The cache is primed with the answers the servers would give:
an Overpass JSON response made from the shipped extract networks/West-Oakland.osm.gz (its
drivable ways and their nodes) and, for ``--place``, a Nominatim search response. The file
names are the ones osmnx looks up: ``sha1(<GET-style request URL>).json`` in
``settings.cache_folder`` (osmnx/_http.py ``_resolve_cache_filepath``), the URL being
``<overpass_url>/interpreter?data=<query>`` (osmnx/_overpass.py ``_overpass_request``) or
``<nominatim_url>/search?format=json&polygon_geojson=1&dedupe=0&limit=50&q=<place>``
(osmnx/_nominatim.py). The Overpass query is rebuilt as osmnx builds it: the query polygon
(the bbox polygon, or the geocoded place polygon read back through osmnx from the primed
cache) buffered by 500 m in UTM, its exterior as "lat lon" pairs with 6 decimals, the "drive"
way filter and the settings string of :func:`covert_sumo.sim.fetch.osmnx_settings`.

Every test runs with HTTP(S)_PROXY pointing at a closed local port, so any request that
osmnx or the probe does make fails at once as it would offline (whether or not the
machine is online): a cache hit proves the key is right, and a miss shows the offline error.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import time
import xml.etree.ElementTree as ET
from collections import OrderedDict
from pathlib import Path
from typing import Any

import pytest
import requests

from covert_sumo.errors import ConfigError, NetworkError
from covert_sumo.sim import fetch
from covert_sumo.sim.network import NETWORKS_DIR, build_network, load_network

WEST_OAKLAND_OSM = NETWORKS_DIR / "West-Oakland.osm.gz"
BBOX = (-122.305, 37.806, -122.293, 37.815)  # inside the extract (networks/README.md)
PLACE = "West Oakland, Oakland, California"
# highway values the osmnx "drive" filter excludes (osmnx/_overpass.py _get_network_filter)
NOT_DRIVE = frozenset("abandoned bridleway bus_guideway construction corridor cycleway elevator escalator footway no "
                      "path pedestrian planned platform proposed raceway razed rest_area service services steps "
                      "track".split())
OFFLINE_PROXY = "http://127.0.0.1:9"  # discard port, nothing listens: connection refused at once


@pytest.fixture(autouse=True)
def offline(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every HTTP request fail fast, as offline (requests reads the proxy from the environment)."""
    for name in ("HTTPS_PROXY", "HTTP_PROXY", "https_proxy", "http_proxy"):
        monkeypatch.setenv(name, OFFLINE_PROXY)
    for name in ("NO_PROXY", "no_proxy", "ALL_PROXY", "all_proxy"):
        monkeypatch.delenv(name, raising=False)


def overpass_response(osm_gz: Path) -> dict[str, Any]:
    """An Overpass API JSON answer (``[out:json]``) with the drivable ways of an extract and their nodes."""
    with gzip.open(osm_gz, "rb") as stream:
        root = ET.parse(stream).getroot()
    nodes: dict[int, dict[str, Any]] = {}
    ways: list[dict[str, Any]] = []
    for element in root:
        tags = {t.get("k"): t.get("v") for t in element.findall("tag")}
        if element.tag == "node":
            node: dict[str, Any] = {"type": "node", "id": int(element.get("id")), "lat": float(element.get("lat")),
                                    "lon": float(element.get("lon"))}
            if tags:
                node["tags"] = tags
            nodes[node["id"]] = node
        elif element.tag == "way":
            highway = tags.get("highway")
            if highway is None or highway in NOT_DRIVE or tags.get("area") == "yes" or tags.get("access") == "private":
                continue
            ways.append({"type": "way", "id": int(element.get("id")),
                         "nodes": [int(nd.get("ref")) for nd in element.findall("nd")], "tags": tags})
    used = sorted({ref for way in ways for ref in way["nodes"] if ref in nodes})
    return {"version": 0.6, "generator": "covert_sumo test: networks/West-Oakland.osm.gz as Overpass JSON",
            "osm3s": {"copyright": "The data included in this document is from www.openstreetmap.org. "
                                   "The data is made available under ODbL."},
            "elements": ways + [nodes[ref] for ref in used]}


def cache_file(ox: Any, url: str) -> Path:
    """osmnx's cache file of a request: sha1 of the GET-style URL, in settings.cache_folder."""
    return Path(ox.settings.cache_folder) / f"{hashlib.sha1(url.encode('utf-8')).hexdigest()}.json"


def overpass_url(ox: Any, polygon: Any) -> str:
    """The GET-style URL osmnx uses as cache key for the drive-network query of ``polygon``."""
    from osmnx import _overpass, projection

    poly_utm, crs_utm = projection.project_geometry(polygon)
    buffered, _ = projection.project_geometry(poly_utm.buffer(500), crs=crs_utm, to_latlong=True)
    coords = buffered.exterior.coords
    coord_str = " ".join(f"{lat:.6f} {lon:.6f}" for lon, lat in coords)
    assert [coord_str] == _overpass._make_overpass_polygon_coord_strs(buffered)  # small area: one request
    way_filter = _overpass._get_network_filter("drive")
    query = f"{_overpass._make_overpass_settings()};(way{way_filter}(poly:{coord_str!r});>;);out;"
    return str(requests.Request("GET", ox.settings.overpass_url.rstrip("/") + "/interpreter",
                                params=OrderedDict(data=query)).prepare().url)


def nominatim_url(ox: Any, place: str) -> str:
    params = OrderedDict([("format", "json"), ("polygon_geojson", 1), ("dedupe", 0), ("limit", 50), ("q", place)])
    return str(requests.Request("GET", ox.settings.nominatim_url.rstrip("/") + "/search", params=params).prepare().url)


def nominatim_response(bbox: tuple[float, float, float, float]) -> list[dict[str, Any]]:
    west, south, east, north = bbox
    ring = [[west, south], [east, south], [east, north], [west, north], [west, south]]
    return [{"place_id": 1, "licence": "Data © OpenStreetMap contributors, ODbL 1.0. http://osm.org/copyright",
             "osm_type": "relation", "osm_id": 1, "lat": str((south + north) / 2), "lon": str((west + east) / 2),
             "class": "boundary", "type": "administrative", "place_rank": 20, "importance": 0.5,
             "addresstype": "suburb", "name": "West Oakland", "display_name": PLACE,
             "boundingbox": [str(south), str(north), str(west), str(east)],
             "geojson": {"type": "Polygon", "coordinates": [ring]}}]


@pytest.fixture(scope="module")
def response() -> dict[str, Any]:
    return overpass_response(WEST_OAKLAND_OSM)


def prime_bbox(cache: Path, bbox: tuple[float, float, float, float], response: dict[str, Any]) -> Path:
    with fetch.osmnx_settings(cache) as ox:
        path = cache_file(ox, overpass_url(ox, ox.utils_geo.bbox_to_poly(bbox)))
    cache.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(response), encoding="utf-8")
    return path


def _check_extract(out: Path, tmp_path: Path) -> dict[str, Any]:
    root = ET.parse(out).getroot()
    assert root.tag == "osm" and root.findall("way") and root.findall("node")
    assert all(w.find("tag[@k='highway']") is not None for w in root.findall("way"))
    lats = [float(n.get("lat")) for n in root.findall("node")]
    assert 37.80 < min(lats) and max(lats) < 37.82
    record = json.loads(fetch.source_path(out).read_text(encoding="utf-8"))
    assert record["attribution"] == "© OpenStreetMap contributors, ODbL 1.0"
    assert record["osmnx_version"] and record["time_utc"] and record["from_cache"] is True
    assert record["ways"] == len(root.findall("way"))
    assert record["sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    net = load_network(build_network(out, cache_dir=tmp_path / "net-cache"))
    assert sum(1 for e in net.getEdges(withInternal=False) if e.allows("passenger")) >= 20
    return record


def test_fetch_bbox_from_the_osmnx_cache(tmp_path, response) -> None:
    cache = tmp_path / "osmnx"
    prime_bbox(cache, BBOX, response)
    started = time.perf_counter()
    out = fetch.fetch_osm(bbox=",".join(map(str, BBOX)), out_path=tmp_path / "wo.osm", cache_dir=cache)
    assert time.perf_counter() - started < 20.0
    assert out == tmp_path / "wo.osm"
    record = _check_extract(out, tmp_path)
    assert record["query"] == {"bbox_wsen": list(BBOX)} and "nominatim" not in record["endpoints"]
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == ["wo.osm", "wo.osm.source.json"]


def test_fetch_place_from_the_osmnx_cache(tmp_path, response) -> None:
    cache = tmp_path / "osmnx"
    cache.mkdir()
    with fetch.osmnx_settings(cache, online=False) as ox:
        cache_file(ox, nominatim_url(ox, PLACE)).write_text(json.dumps(nominatim_response(BBOX)), encoding="utf-8")
        polygon = ox.geocode_to_gdf(PLACE).union_all()  # read back from the primed cache, as graph_from_place does
        cache_file(ox, overpass_url(ox, polygon)).write_text(json.dumps(response), encoding="utf-8")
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


def test_fetch_command(tmp_path, response, capsys) -> None:
    import argparse

    cache = tmp_path / "osmnx"
    prime_bbox(cache, BBOX, response)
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
