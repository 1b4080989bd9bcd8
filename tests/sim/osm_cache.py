"""OSM downloads in tests, through osmnx's own HTTP response cache (shared by test_fetch and test_run_cli).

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

The fixture ``offline``, autouse in the test modules that import it, points HTTP(S)_PROXY at a
closed local port, so any request that osmnx or the probe does make fails at once as it would
offline (whether or not the machine is online): a cache hit proves the key is right, and a miss
shows the offline error.
"""

from __future__ import annotations

import functools
import gzip
import hashlib
import json
import xml.etree.ElementTree as ET
from collections import OrderedDict
from pathlib import Path
from typing import Any

import pytest
import requests

from covert_sumo.sim import fetch
from covert_sumo.sim.network import NETWORKS_DIR

WEST_OAKLAND_OSM = NETWORKS_DIR / "West-Oakland.osm.gz"
BBOX = (-122.305, 37.806, -122.293, 37.815)  # W, S, E, N [deg], inside the extract (networks/README.md)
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


@functools.lru_cache(maxsize=1)
def overpass_response(osm_gz: Path = WEST_OAKLAND_OSM) -> str:
    """An Overpass API JSON answer (``[out:json]``, as text) with the drivable ways of an extract and their nodes."""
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
    return json.dumps({"version": 0.6, "generator": f"covert_sumo test: {osm_gz.name} as Overpass JSON",
                       "osm3s": {"copyright": "The data included in this document is from www.openstreetmap.org. "
                                              "The data is made available under ODbL."},
                       "elements": ways + [nodes[ref] for ref in used]})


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


def prime_bbox(cache: Path, bbox: tuple[float, float, float, float] = BBOX) -> Path:
    """Store the West-Oakland :func:`overpass_response` as osmnx's cached answer for ``bbox``; returns the file."""
    with fetch.osmnx_settings(cache) as ox:
        path = cache_file(ox, overpass_url(ox, ox.utils_geo.bbox_to_poly(bbox)))
    cache.mkdir(parents=True, exist_ok=True)
    path.write_text(overpass_response(), encoding="utf-8")
    return path


def prime_place(cache: Path, place: str = PLACE, bbox: tuple[float, float, float, float] = BBOX) -> None:
    """Store a Nominatim answer (``place`` is the polygon of ``bbox``) and the West-Oakland Overpass answer for it."""
    cache.mkdir(parents=True, exist_ok=True)
    with fetch.osmnx_settings(cache, online=False) as ox:
        cache_file(ox, nominatim_url(ox, place)).write_text(json.dumps(nominatim_response(bbox)), encoding="utf-8")
        polygon = ox.geocode_to_gdf(place).union_all()  # read back from the primed cache, as graph_from_place does
        cache_file(ox, overpass_url(ox, polygon)).write_text(overpass_response(), encoding="utf-8")
