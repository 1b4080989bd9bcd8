"""Tests of ``covert-sumo run`` as a chain: fetch (--place/--bbox) → build → route → run → export.

Every test calls :func:`covert_sumo.cli.main` in-process and runs offline (HTTP(S)_PROXY at a
closed local port, see osm_cache.py); ``--place``/``--bbox`` are served by osmnx's own response
cache, primed with answers made from networks/West-Oakland.osm.gz (no osmnx function replaced).
"""

from __future__ import annotations

import argparse
import json
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from cli_helpers import cli, one_error

from covert_sumo import run_cli
from covert_sumo.cli import main
from covert_sumo.errors import OutputError
from covert_sumo.export import trace_exporter_path
from covert_sumo.sim.network import default_cache_dir

from .osm_cache import BBOX, PLACE, WEST_OAKLAND_OSM, offline, prime_bbox, prime_place  # noqa: F401 (offline: autouse)

EXPORT_FILES = ("tracks.geojson", "tracks.kml", "tracks.gpx", "replay.html")
RUN_FILES = ("steps.csv", "summary.json", "uav_fcd.xml", "tracks.png")
# West-Oakland extract bounds (networks/README.md), with a margin for the UAV around the target [deg]
LON_RANGE = (-122.32, -122.28)
LAT_RANGE = (37.80, 37.82)


@pytest.fixture
def net_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Build the fetched extracts' SUMO networks in ``tmp_path``, not in networks/.cache (tests leave no trace)."""
    from covert_sumo.sim import network

    cache = tmp_path / "net-cache"
    monkeypatch.setattr(network, "default_cache_dir", lambda: cache)
    return cache


def _geojson_tracks(path: Path) -> dict[str, list[list[float]]]:
    """Role -> positions ([lon, lat] [deg], maybe with z [m]) of the track LineStrings of a tracks.geojson."""
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data["type"] == "FeatureCollection"
    return {f["properties"]["role"]: f["geometry"]["coordinates"] for f in data["features"]
            if f["properties"].get("kind") == "track" and f["geometry"]["type"] == "LineString"}


def test_run_on_an_osm_extract_exports_every_format(tmp_path, capsys) -> None:
    out = tmp_path / "oakland"
    code, lines, err = cli(capsys, "run", "--osm", WEST_OAKLAND_OSM, "--route", "west-oakland-2",
                           "--max-slots", "40", "--out", out)
    assert code == 0 and err == ["covert-sumo: warning: route west-oakland-2: 224 m of its 1046 m (2 edge(s)) have "
                                 "lanes faster than the UAV's v_max = 20 m/s (up to 27.8 m/s); the UAV cannot keep up "
                                 "there (`covert-sumo routes` lists auto routes it can follow)"]
    assert all((out / name).is_file() for name in RUN_FILES)
    tracks = _geojson_tracks(out / "tracks.geojson")
    assert set(tracks) == {"target", "uav"} and all(len(points) == 41 for points in tracks.values())
    for lon, lat, *_ in tracks["target"] + tracks["uav"]:  # [lon, lat] or [lon, lat, z]
        assert LON_RANGE[0] < lon < LON_RANGE[1] and LAT_RANGE[0] < lat < LAT_RANGE[1]
    geo_written = ["datapackage.json", "uav_fcd_geo.xml", "tracks.geojson", "steps.geojson", "zones.geojson",
                   "tracks.kml"]
    assert ET.parse(out / "tracks.kml").getroot().tag.endswith("kml")
    if trace_exporter_path() is not None:
        assert ET.parse(out / "tracks.gpx").getroot().tag.endswith("gpx")
        geo_written += ["tracks.gpx"]
    assert (out / "replay.html").read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    after = lines[lines.index(f"output: {out}") + 1:]
    assert [line for line in after if line.startswith("export: ")] == [f"export: {out / name}" for name in
                                                                       [*geo_written, "replay.html"]]
    assert not any(p.name.startswith(".") for p in out.iterdir())  # no staging files left


def test_no_export_writes_no_export_file(tmp_path, capsys) -> None:
    out = tmp_path / "oakland"
    code, lines, _ = cli(capsys, "run", "--osm", WEST_OAKLAND_OSM, "--route", "west-oakland-2", "--max-slots", "10",
                         "--out", out, "--no-export")
    assert code == 0 and lines[-1] == f"output: {out}"
    assert all((out / name).is_file() for name in RUN_FILES)
    assert not any((out / name).exists() for name in EXPORT_FILES)


def test_synthetic_network_exports_the_replay_only(nets, tmp_path, capsys) -> None:
    path, route = nets["straight"]
    out = tmp_path / "straight"
    code, lines, err = cli(capsys, "run", "--net", path, "--route", ",".join(route), "--slots-to-finish", "20",
                           "--out", out)
    assert code == 0 and err == []
    assert [name for name in EXPORT_FILES if (out / name).exists()] == ["replay.html"]
    assert f"export: {out / 'replay.html'}" in lines
    skipped = [line for line in lines if line.startswith("export skipped")]
    assert [line.split(":")[0] for line in skipped] == [f"export skipped {fmt}"
                                                         for fmt in ("fcd", "geojson", "kml", "gpx")]
    assert all("has no geo projection" in line for line in skipped)


def test_export_false_in_the_config_file(nets, tmp_path, capsys) -> None:
    path, route = nets["straight"]
    config = tmp_path / "run.toml"
    config.write_text(f'net = "{path}"\nroute = {json.dumps(route)}\nslots_to_finish = 15\nexport = false\n')
    code, _, _ = cli(capsys, "run", "--config", config, "--out", tmp_path / "quiet")
    assert code == 0 and (tmp_path / "quiet" / "summary.json").is_file()
    assert not (tmp_path / "quiet" / "replay.html").exists()
    config.write_text(f'net = "{path}"\nexport = "no"\n')
    one_error(cli(capsys, "run", "--config", config, "--out", tmp_path / "bad"), str(config), "export = 'no'",
                   "accepted is true or false")
    assert not (tmp_path / "bad").exists()


def test_failed_export_leaves_the_results_complete(nets, tmp_path, capsys, monkeypatch) -> None:
    def broken(run_dir: Path) -> None:
        raise OutputError(f"{run_dir}: simulated full disk")

    monkeypatch.setattr(run_cli, "export_report", broken)
    path, route = nets["straight"]
    out = tmp_path / "straight"
    result = cli(capsys, "run", "--net", path, "--route", ",".join(route), "--slots-to-finish", "15", "--out", out)
    one_error(result, str(out), "the results are written", "simulated full disk", "covert-sumo export",
                   "--no-export")
    assert f"output: {out}" in result[1]
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["metrics"]["slots"] >= 15 and all((out / name).is_file() for name in RUN_FILES)


def test_run_place_fetches_builds_routes_and_runs(tmp_path, capsys, net_cache) -> None:
    cache, extract, out = tmp_path / "osmnx", tmp_path / "maps" / "west-oakland.osm", tmp_path / "place-run"
    prime_place(cache, PLACE, BBOX)
    code, lines, err = cli(capsys, "run", "--place", PLACE, "--osm-out", extract, "--osm-cache", cache,
                           "--max-slots", "20", "--out", out)
    assert code == 0 and err == []
    assert lines[0].startswith(f"extract: {extract} (") and "from the osmnx cache" in lines[0]
    assert lines[1] == "map data © OpenStreetMap contributors, ODbL 1.0"
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["config"]["sim"]["osm"] == str(extract) and summary["config"]["sim"]["route"] == "auto"
    assert summary["metrics"]["from_osm"] and summary["metrics"]["slots"] == 20
    assert Path(summary["metrics"]["network"]).parent == net_cache
    source = json.loads(extract.with_name(extract.name + ".source.json").read_text(encoding="utf-8"))
    assert source["query"] == {"place": PLACE}
    tracks = _geojson_tracks(out / "tracks.geojson")  # the fetched extract is geo-referenced
    assert all(LON_RANGE[0] < point[0] < LON_RANGE[1] for point in tracks["target"])
    again = cli(capsys, "run", "--place", PLACE, "--osm-out", extract, "--osm-cache", cache, "--max-slots", "5",
                "--no-export", "--out", tmp_path / "again")  # the same place again, still offline: the cache serves it
    assert again[0] == 0 and again[1][0].startswith(f"extract: {extract} (")


def test_run_bbox_from_the_config_file(tmp_path, capsys, net_cache) -> None:
    cache, extract = tmp_path / "osmnx", tmp_path / "box.osm.gz"
    prime_bbox(cache, BBOX)
    config = tmp_path / "run.toml"
    config.write_text(f"bbox = {list(BBOX)}\nmax_slots = 10\nexport = false\n")
    code, lines, _ = cli(capsys, "run", "--config", config, "--osm-out", extract, "--osm-cache", cache,
                         "--out", tmp_path / "box-run")
    assert code == 0 and lines[0].startswith(f"extract: {extract} (")
    summary = json.loads((tmp_path / "box-run" / "summary.json").read_text(encoding="utf-8"))
    assert summary["config"]["sim"]["osm"] == str(extract) and summary["metrics"]["slots"] == 10


def test_place_default_extract_path_is_in_the_network_cache() -> None:
    parser = argparse.ArgumentParser()
    run_cli.add_run_arguments(parser)
    plan = run_cli.plan_from_args(parser.parse_args(["--place", PLACE, "--route", "west-oakland-1"]))
    assert plan.fetch is not None and plan.fetch.place == PLACE and plan.export
    assert plan.fetch.out_path == default_cache_dir() / "osm" / "West-Oakland-Oakland-California.osm"
    assert plan.mission.sim.osm == str(plan.fetch.out_path) and plan.mission.sim.route == "west-oakland-1"


@pytest.mark.parametrize("argv, needles", [
    (["--place", PLACE, "--osm", "networks/West-Oakland.osm.gz"], ["--osm", "--place", "accepted is one map source"]),
    (["--bbox=" + ",".join(map(str, BBOX)), "--net", "x.net.xml"], ["--net", "--bbox", "accepted is one map source"]),
    (["--place", PLACE, "--bbox=" + ",".join(map(str, BBOX))], ["--place", "--bbox", "accepted is one map source"]),
    (["--osm-out", "x.osm"], ["--osm-out x.osm", "used only with --place NAME or --bbox"]),
    (["--place", PLACE, "--osm-out", "x.txt"], ["--osm-out x.txt", "ending in .osm or .osm.gz"]),
    (["--bbox=1,2,3"], ["bbox='1,2,3'", "expected W,S,E,N"]),
    (["--place", "  "], ["--place '  '", "accepted is a place name"]),
])
def test_bad_map_source_is_one_line(tmp_path, capsys, argv, needles) -> None:
    one_error(cli(capsys, "run", *argv, "--out", tmp_path / "out"), *needles)
    assert not (tmp_path / "out").exists()


def test_config_file_map_source_conflicts_with_place(tmp_path, capsys) -> None:
    config = tmp_path / "run.toml"
    config.write_text('osm = "elsewhere.osm"\n')
    one_error(cli(capsys, "run", "--config", config, "--place", PLACE, "--out", tmp_path / "out"),
                   f"{config}: osm", "--place", "accepted is one map source")


def test_uncached_place_offline_fails_at_once_without_output(tmp_path, capsys) -> None:
    out, extract = tmp_path / "out", tmp_path / "kotka.osm"
    started = time.perf_counter()
    result = cli(capsys, "run", "--place", "Kotka, Finland", "--osm-out", extract, "--osm-cache",
                 tmp_path / "empty-cache", "--out", out)
    assert time.perf_counter() - started < 5.0  # (includes osmnx's fixed 1 s Nominatim pause)
    one_error(result, "'Kotka, Finland'", "network access", "--osm")
    assert not out.exists() and not extract.exists()


def test_bad_out_fails_before_the_download(tmp_path, capsys) -> None:
    (tmp_path / "a-file").write_text("not a folder\n")
    line = one_error(cli(capsys, "run", "--place", "Kotka, Finland", "--osm-out", tmp_path / "kotka.osm",
                              "--osm-cache", tmp_path / "empty-cache", "--out", tmp_path / "a-file" / "run"),
                          "--out", "is a file, not a folder")
    assert "network access" not in line and not (tmp_path / "empty-cache").exists()


def test_default_run_names_tell_the_maps_apart() -> None:
    from covert_sumo.model import sumo
    from covert_sumo.sim.output import default_run_name

    assert default_run_name(sumo()) == "helsinki-1-heading-route-aware-lam5-seed1"
    assert default_run_name(sumo({"osm": "networks/West-Oakland.osm.gz", "route": "auto"})) == \
        "West-Oakland-auto-heading-route-aware-lam5-seed1"
    assert default_run_name(sumo({"net": "/x/hill5m.net.xml", "route": ("W2E",), "seed": 3})) == \
        "hill5m-custom-heading-route-aware-lam5-seed3"


def test_a_rerun_into_the_same_folder_leaves_no_stale_export(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    args = ["run", "--osm", str(WEST_OAKLAND_OSM), "--route", "west-oakland-2", "--max-slots", "15", "--out", str(out)]
    assert main(args) == 0
    assert (out / "tracks.geojson").is_file() and (out / "replay.html").is_file()
    assert main([*args, "--no-export"]) == 0
    assert not any((out / name).exists() for name in ("tracks.geojson", "tracks.kml", "tracks.gpx", "replay.html"))
    assert (out / "steps.csv").is_file()
    capsys.readouterr()


def test_run_names_tell_altitude_and_terrain_apart() -> None:
    from covert_sumo.model import sumo
    from covert_sumo.sim.output import default_run_name

    assert default_run_name(sumo({"altitude_mode": "sea-level"})).endswith("-seed1-sea-level")
    assert default_run_name(sumo({"osm": "networks/West-Oakland.osm.gz", "route": "auto",
                                  "heightmap": "/x/srtm.tif"})) == \
        "West-Oakland-auto-heading-route-aware-lam5-seed1-demsrtm"


@pytest.mark.parametrize(("values", "warning"), [
    ({}, "faster than the UAV's v_max = 20 m/s"),
    ({"team.uavs": 2, "team.uav": [{"v_max": 25.0}]}, "faster than the team's largest v_max = 25 m/s"),
    ({"team.uavs": 2, "team.uav": [{"model": "fixed-wing"}]}, None),  # 30 m/s: faster than the route's 27.8 m/s
])
def test_the_fast_lane_warning_is_against_the_teams_fastest_uav(values, warning) -> None:
    from covert_sumo.model import sumo
    from covert_sumo.sim.cosim import prepare

    mission = sumo({"route": "west-oakland-2", **values})
    line = run_cli.fast_route_warning(mission, prepare(mission))
    assert line is None if warning is None else warning in line
