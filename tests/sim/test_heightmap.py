"""Real roads over terrain: a GeoTIFF elevation model gives an OSM extract's roads their z.

The DEMs are written here with Pillow (a matplotlib dependency) as float32 GeoTIFFs in WGS 84
lon/lat: the three GeoTIFF tags ModelPixelScale (33550), ModelTiepoint (33922) and
GeoKeyDirectory (34735: geographic model, pixel is area, EPSG:4326), which GDAL, and so
netconvert's ``--heightmap.geotiff``, reads.
"""

from __future__ import annotations

import csv
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from covert_sumo.cli import main
from covert_sumo.errors import ConfigError, InputFileError
from covert_sumo.export import GPX10_NS, trace_exporter_path
from covert_sumo.model import sumo
from covert_sumo.sim.network import NETWORKS_DIR, build_network, load_network

WEST_OAKLAND = NETWORKS_DIR / "West-Oakland.osm.gz"
BOX = (-122.32, 37.80, -122.28, 37.82)  # W, S, E, N [deg] around the West-Oakland extract
KML = "http://www.opengis.net/kml/2.2"
RISE_M = 60.0  # the DEM rises linearly from 0 m at the west edge to 60 m at the east edge


def write_dem(path: Path, box: tuple[float, float, float, float], z_of_lon, shape=(100, 200)) -> Path:
    """A north-up float32 GeoTIFF over ``box`` whose elevation [m] depends on the pixel centre's longitude."""
    from PIL import Image, TiffImagePlugin

    west, south, east, north = box
    rows, cols = shape
    lon = west + (np.arange(cols) + 0.5) * (east - west) / cols
    z = np.tile(np.asarray(z_of_lon(lon), dtype=np.float32), (rows, 1))
    tags = TiffImagePlugin.ImageFileDirectory_v2()
    tags[33550], tags.tagtype[33550] = ((east - west) / cols, (north - south) / rows, 0.0), 12  # doubles
    tags[33922], tags.tagtype[33922] = (0.0, 0.0, 0.0, west, north, 0.0), 12
    tags[34735], tags.tagtype[34735] = (1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326), 3  # shorts
    Image.fromarray(z, mode="F").save(path, tiffinfo=tags)
    return path


def ramp(lon):
    return RISE_M * (lon - BOX[0]) / (BOX[2] - BOX[0])


@pytest.fixture(scope="module")
def dem(tmp_path_factory) -> Path:
    return write_dem(tmp_path_factory.mktemp("dem") / "ramp.tif", BOX, ramp)


def test_heightmap_gives_the_roads_the_dem_elevation(dem, tmp_path) -> None:
    flat = build_network(WEST_OAKLAND, cache_dir=tmp_path)
    hilly = build_network(WEST_OAKLAND, cache_dir=tmp_path, heightmap=dem)
    assert hilly != flat and build_network(WEST_OAKLAND, cache_dir=tmp_path, heightmap=dem) == hilly  # cached
    net = load_network(hilly)
    points = [p for e in net.getEdges(withInternal=False) for lane in e.getLanes() for p in lane.getShape3D()]
    errors = []
    for x, y, z in points:
        lon, lat = net.convertXY2LonLat(x, y)
        errors.append(abs(z - float(ramp(lon))))
    assert max(errors) < 0.5  # one DEM pixel is 0.3 m of rise
    zs = [p[2] for p in points]
    assert max(zs) - min(zs) > 10.0
    assert [lane.getShape3D() for e in load_network(flat).getEdges() for lane in e.getLanes()][0][0][2] == 0.0


def test_mission_over_real_terrain(dem, tmp_path, capsys) -> None:
    out = tmp_path / "run"
    code = main(["run", "--osm", str(WEST_OAKLAND), "--heightmap", str(dem), "--route", "west-oakland-2",
                 "--altitude-mode", "sea-level", "--altitude-asl-m", "100", "--max-slots", "40", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    with (out / "steps.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    target_z = [float(r["target_z"]) for r in rows]
    assert max(target_z) - min(target_z) > 1.0  # the target drives up or down the DEM's slope
    assert {float(r["uav_z"]) for r in rows} == {100.0}
    d, d3 = float(rows[10]["d"]), float(rows[10]["d_3d"])
    assert d3 == pytest.approx(math.hypot(d, 100.0 - target_z[10]), rel=1e-8)
    assert "altitude 100.0 m above sea level" in capsys.readouterr().out
    geojson = json.loads((out / "tracks.geojson").read_text())
    track = next(f for f in geojson["features"] if f["id"] == "target-track")["geometry"]["coordinates"]
    assert [p[2] for p in track] == pytest.approx(target_z, abs=1e-3)  # with a DEM z is above sea level
    if trace_exporter_path() is None:
        return
    kml, gpx = (ET.parse(out / name).getroot() for name in ("tracks.kml", "tracks.gpx"))
    assert {e.text for e in kml.iter(f"{{{KML}}}altitudeMode")} == {"absolute"}  # z above sea level here
    gpx_points = {trk.findtext(f"{{{GPX10_NS}}}name"): trk.findall(f".//{{{GPX10_NS}}}trkpt")
                  for trk in gpx.iter(f"{{{GPX10_NS}}}trk")}
    assert [float(p.findtext(f"{{{GPX10_NS}}}ele")) for p in gpx_points["target"]] == \
        pytest.approx(target_z, abs=1e-3)
    assert {float(p.findtext(f"{{{GPX10_NS}}}ele")) for p in gpx_points["uav"]} == {100.0}
    assert [c.tag.split("}")[1] for c in gpx_points["uav"][0]] == ["ele", "time"]  # GPX 1.0 order


def test_bad_heightmaps_are_refused_in_one_line(dem, tmp_path, capsys) -> None:
    text = tmp_path / "dem.tif"
    text.write_text("not a raster\n")
    far = write_dem(tmp_path / "far.tif", (10.0, 50.0, 10.1, 50.1), lambda lon: 100.0 + 0.0 * lon, (20, 20))
    half = write_dem(tmp_path / "half.tif", (BOX[0], BOX[1], -122.30, BOX[3]), ramp, (50, 50))  # the west half
    cases = [
        (["--heightmap", str(text)], f"{text}: not a TIFF file; expected a GeoTIFF"),
        (["--heightmap", str(far)], f"{far}: covers lon 10.0000..10.1000, lat 50.0000..50.1000, not all the roads "
                                    "(lon -122."),
        (["--heightmap", str(half)], f"{half}: covers lon -122.3200..-122.3000, lat 37.8000..37.8200, not all the "
                                     "roads (lon -122."),
        (["--heightmap", str(tmp_path / "missing.tif")], "missing.tif: heightmap not found"),
    ]
    for flags, message in cases:
        out = tmp_path / "never"
        code = main(["run", "--osm", str(WEST_OAKLAND), "--route", "west-oakland-2", *flags, "--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and message in err, err
        assert not out.exists()
    with pytest.raises(ConfigError, match="a heightmap gives the roads their elevation while the network is built"):
        sumo({"net": "x.net.xml", "heightmap": str(dem)})
    with pytest.raises(InputFileError, match="netconvert cannot read it as a GeoTIFF"):
        broken = tmp_path / "broken.tif"
        broken.write_bytes(b"II*\0" + b"\0" * 64)  # TIFF magic, no image
        build_network(WEST_OAKLAND, cache_dir=tmp_path / "cache", heightmap=broken)
