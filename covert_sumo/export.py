"""Export a ``covert-sumo run`` folder to the formats other tools open.

From ``results/<run>/`` (``steps.csv``, ``summary.json``, ``uav_fcd.xml``; see
:mod:`covert_sumo.sim.output`) and the run's SUMO network, :func:`export_run` writes into the
same folder (or ``out_dir``):

- ``tracks.geojson`` — RFC 7946 FeatureCollection in lon/lat (WGS 84; on networks with
  elevation, built with a DEM, positions carry z [m] above sea level as their third value; the
  per-point properties always have ``target_z`` and ``uav_z``): the target's and the UAV's tracks as LineStrings, one Point per observation k with that row's metrics as
  properties (d, α, |Δα|, |Δd|, κ, ν, in-zone flag, phase, replan reason, ...), and the
  nominal zone Φ(q[k]) (annulus R1..R2, sector μ behind the measured target, the zone the
  in-zone flag is measured against) as a Polygon at each replan. Tracks use the lon/lat
  columns of ``steps.csv`` (SUMO's conversion); zone outlines are converted from network x/y
  with pyproj and the network's own ``<location projParameter=.. netOffset=..>``.
  Opens in QGIS, geojson.io, kepler.gl.
- ``tracks.kml`` and ``tracks.gpx`` — written by SUMO's own ``tools/traceExporter.py``
  (``--fcd-input <geo FCD> --kml-output .. --gpx-output ..``) from a geo FCD file (x = lon,
  y = lat, as ``sumo --fcd-output.geo`` writes it) made from ``uav_fcd.xml``; afterwards the
  KML gets the ``gx`` namespace declaration its ``gx:labelVisibility`` needs, and the GPX
  the GPX 1.0 namespace, a creator and ISO 8601 times (SUMO writes seconds; the base date is
  midnight UTC of the day the run was written). Both get the altitude z of ``steps.csv``: KML
  coordinates ``lon,lat,z`` with ``altitudeMode`` ``relativeToGround`` on networks without
  elevation (z is then the height above the ground: the UAV flies at h) and ``absolute`` on
  networks with elevation (built with a DEM), where GPX trackpoints also get ``<ele>``.
- ``replay.html`` — one self-contained page (no network access, data embedded as JSON): the
  road network's lanes, the target and UAV moving with a time slider and a play button, the
  zone at each slot, the curves of κ, d, ν and the UAV's height above the target below, and the OSM attribution. ``#t=K`` in the
  URL shows slot K (``#t=K&play`` also starts playing). For tests the page reports itself in
  ``<output id="status" data-ready data-errors data-slot data-target data-uav>``.

Networks without a geo projection (the synthetic test networks) get only the replay; the
geo formats are skipped, with the reason in ``ExportReport.skipped`` (:func:`export_report`).
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import functools
import gzip
import json
import math
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

from covert_sumo.atomic import copy_atomic, write_text_atomic
from covert_sumo.config import check_output_dir
from covert_sumo.errors import ConfigError, InputFileError, OutputError

OSM_ATTRIBUTION = "© OpenStreetMap contributors, ODbL 1.0"
FORMATS = ("geojson", "kml", "gpx", "html")
FILE_NAMES = {"geojson": "tracks.geojson", "kml": "tracks.kml", "gpx": "tracks.gpx", "html": "replay.html"}
RUN_FILES = ("steps.csv", "summary.json", "uav_fcd.xml")
TARGET_COLOUR = "#d62728"
UAV_COLOUR = "#1f77b4"
ZONE_COLOUR = "#2ca02c"
ARC_POINTS = 24  # vertices per zone arc
COORD_DECIMALS = 7  # ~1 cm in lon/lat
VIEW_MARGIN_M = 250.0  # network drawn this far around the tracks in the replay
TRACE_EXPORTER_TIMEOUT_S = 120.0
KML_GX_NS = "http://www.google.com/kml/ext/2.2"
GPX10_NS = "http://www.topografix.com/GPX/1/0"
_STRING_COLUMNS = frozenset({"target_edge", "target_lane", "out_cause", "phase", "replan_reason"})
_INT_COLUMNS = frozenset({"slot"})
_BOOL_COLUMNS = frozenset({"in_zone", "replanned"})


@dataclass
class RunData:
    """A run folder read back: typed ``steps.csv`` rows and ``summary.json``."""

    run_dir: Path
    rows: list[dict[str, Any]]
    summary: dict[str, Any]

    @property
    def metrics(self) -> dict[str, Any]:
        return self.summary.get("metrics", {})

    @property
    def config(self) -> dict[str, Any]:
        return self.summary.get("config", {})

    @property
    def shape(self) -> tuple[float, float, float]:
        """Zone (R1 [m], R2 [m], μ [rad]) of the run (paper defaults if not recorded)."""
        s = self.config.get("shape") or {}
        return float(s.get("r1_m", 50.0)), float(s.get("r2_m", 80.0)), float(s.get("mu_rad", math.pi / 4.0))

    @property
    def slot_s(self) -> float:
        return float((self.config.get("limits") or {}).get("slot_s", 1.0))

    @property
    def from_osm(self) -> bool:
        return bool(self.metrics.get("from_osm", False))

    @property
    def title(self) -> str:
        m = self.metrics
        parts = [str(m.get("route_label") or self.run_dir.name)]
        if m.get("planner"):
            parts.append(f"planner {m['planner']}")
        if m.get("predictor"):
            parts.append(f"predictor {m['predictor']}")
        if m.get("lambda") is not None:
            parts.append(f"lambda {m['lambda']:g}")
        if m.get("seed") is not None:
            parts.append(f"seed {m['seed']}")
        return ", ".join(parts)


@dataclass(frozen=True)
class NetGeo:
    """The geo-reference of a SUMO network: x/y [m] -> lon/lat [deg] with its own projection."""

    proj_parameter: str
    offset: tuple[float, float]

    def lonlat(self, x: Any, y: Any) -> tuple[Any, Any]:
        """lon, lat [deg] of network x, y [m] (scalars or sequences), as ``sumolib``'s ``convertXY2LonLat``."""
        import numpy as np

        proj = _proj(self.proj_parameter)
        return proj(np.asarray(x, dtype=float) - self.offset[0], np.asarray(y, dtype=float) - self.offset[1],
                    inverse=True)


@functools.lru_cache(maxsize=8)
def _proj(parameter: str) -> Any:
    import pyproj

    return pyproj.Proj(parameter)


@dataclass
class ExportReport:
    """Files written and formats skipped (with the reason) by :func:`export_report`."""

    written: list[Path] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)


def _value(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in _STRING_COLUMNS:
        return text
    if column in _BOOL_COLUMNS:
        return text == "True"
    if column in _INT_COLUMNS:
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def read_run(run_dir: str | os.PathLike[str]) -> RunData:
    """Read ``steps.csv`` and ``summary.json`` of a run folder; :class:`InputFileError` if unusable."""
    folder = Path(run_dir)
    if not folder.is_dir():
        raise InputFileError(f"{folder}: run folder not found; expected a folder written by `covert-sumo run`")
    for name in RUN_FILES:
        if not (folder / name).is_file():
            raise InputFileError(f"{folder}: no {name}; expected a folder written by `covert-sumo run` "
                                 f"({', '.join(RUN_FILES)})")
    try:
        with (folder / "steps.csv").open(newline="", encoding="utf-8") as stream:
            reader = csv.DictReader(stream)
            missing = {"time_s", "slot", "target_x", "target_y", "target_heading", "uav_x", "uav_y",
                       "uav_heading"} - set(reader.fieldnames or ())
            if missing:
                raise InputFileError(f"{folder / 'steps.csv'}: columns {', '.join(sorted(missing))} missing; "
                                     "expected steps.csv of covert_sumo.sim.output")
            rows = [{c: _value(c, v) for c, v in row.items()} for row in reader]
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, csv.Error) as exc:
        raise InputFileError(f"{folder}: unreadable run files ({exc}); expected a folder written by "
                             "`covert-sumo run`") from exc
    if not rows:
        raise InputFileError(f"{folder / 'steps.csv'}: no rows; expected at least one observation")
    return RunData(folder, rows, summary)


def resolve_net(run: RunData, net_path: str | os.PathLike[str] | None) -> Path:
    """``net_path``, else the network recorded in ``summary.json``; :class:`InputFileError` if missing."""
    if net_path is not None:
        path = Path(net_path)
    else:
        recorded = run.metrics.get("network")
        if not recorded:
            raise InputFileError(f"{run.run_dir / 'summary.json'}: no network recorded; pass the .net.xml (--net)")
        path = Path(recorded)
        if not path.is_absolute() and not path.is_file():
            path = run.run_dir / path
    if not path.is_file():
        raise InputFileError(f"{path}: SUMO network not found; pass the run's .net.xml with --net "
                             "(it is rebuilt by `covert-sumo run` into networks/.cache)")
    return path


def net_geo(net_path: str | os.PathLike[str]) -> NetGeo | None:
    """The ``<location>`` projection of a ``.net.xml`` (None when the network is not geo-referenced)."""
    path = Path(net_path)
    with path.open("rb") as raw:
        gz = raw.read(2) == b"\x1f\x8b"
    try:
        with (gzip.open(path, "rb") if gz else path.open("rb")) as stream:
            for _, element in ET.iterparse(stream, events=("start",)):
                if element.tag == "location":
                    proj = (element.get("projParameter") or "!").strip()
                    if proj in ("", "!"):
                        return None
                    ox, oy = (float(v) for v in (element.get("netOffset") or "0,0").split(","))
                    return NetGeo(proj, (ox, oy))
                if element.tag in ("edge", "junction"):
                    break
    except (ET.ParseError, OSError, ValueError) as exc:
        raise InputFileError(f"{path}: unreadable SUMO network ({exc}); expected a .net.xml") from exc
    return None


def zone_outline_xy(x: float, y: float, heading: float, r1: float, r2: float, mu: float,
                    n: int = ARC_POINTS) -> list[tuple[float, float]]:
    """Closed counter-clockwise ring [m] of Φ(q): outer arc R2, then inner arc R1, across the sector μ."""
    axis = heading + math.pi
    angles = [axis - mu / 2.0 + mu * i / (n - 1) for i in range(n)]
    ring = [(x + r2 * math.cos(a), y + r2 * math.sin(a)) for a in angles]
    if r1 > 0.0:
        ring += [(x + r1 * math.cos(a), y + r1 * math.sin(a)) for a in reversed(angles)]
    else:
        ring.append((x, y))
    ring.append(ring[0])
    return ring


def _round(v: float) -> float:
    return round(float(v), COORD_DECIMALS)


def _finite(*values: Any) -> bool:
    return all(isinstance(v, float) and math.isfinite(v) for v in values)


def _position(row: dict[str, Any], role: str, with_z: bool) -> list[float]:
    """[lon, lat] [deg] of the target or the UAV in a ``steps.csv`` row, and z [m] above sea level if ``with_z``."""
    position = [_round(row[f"{role}_lon"]), _round(row[f"{role}_lat"])]
    return position + [round(row[f"{role}_z"], 3)] if with_z else position


def geojson_dict(run: RunData, geo: NetGeo) -> dict[str, Any]:
    """The GeoJSON FeatureCollection of a run (see module docstring)."""
    rows = run.rows
    r1, r2, mu = run.shape
    altitudes = track_altitudes(run)
    with_z = altitudes is not None and altitudes[1]  # RFC 7946 z is above sea level: only known with elevation
    features: list[dict[str, Any]] = []
    for role, colour, label in (("target", TARGET_COLOUR, "target (SUMO vehicle)"), ("uav", UAV_COLOUR, "UAV")):
        coords = [_position(r, role, with_z) for r in rows if _finite(r.get(f"{role}_lon"), r.get(f"{role}_lat"))]
        features.append({"type": "Feature", "id": f"{role}-track",
                         "geometry": {"type": "LineString", "coordinates": coords},
                         "properties": {"kind": "track", "role": role, "name": f"{label} track",
                                        "stroke": colour, "stroke-width": 3 if role == "target" else 2,
                                        "begin_s": rows[0]["time_s"], "end_s": rows[-1]["time_s"],
                                        "points": len(coords)}})
    for r in rows:
        if not _finite(r.get("uav_lon"), r.get("uav_lat")):
            continue
        props = {"kind": "step", "role": "uav", "marker-color": UAV_COLOUR, "marker-size": "small"}
        props.update({k: v for k, v in r.items()})
        features.append({"type": "Feature", "id": f"step-{r['slot']}",
                         "geometry": {"type": "Point", "coordinates": _position(r, "uav", with_z)},
                         "properties": props})
    for r in rows:
        if not r.get("replanned"):
            continue
        ring_xy = zone_outline_xy(r["target_x"], r["target_y"], r["target_heading"], r1, r2, mu)
        lon, lat = geo.lonlat([p[0] for p in ring_xy], [p[1] for p in ring_xy])
        ring = [[_round(a), _round(b)] for a, b in zip(lon, lat, strict=True)]
        features.append({"type": "Feature", "id": f"zone-{r['slot']}",
                         "geometry": {"type": "Polygon", "coordinates": [ring]},
                         "properties": {"kind": "zone", "slot": r["slot"], "time_s": r["time_s"],
                                        "replan_reason": r.get("replan_reason"), "uav_in_zone": r.get("in_zone"),
                                        "r1_m": r1, "r2_m": r2, "mu_rad": mu, "fill": ZONE_COLOUR,
                                        "fill-opacity": 0.15, "stroke": ZONE_COLOUR,
                                        "description": "nominal zone Phi(q[k]) behind the measured target at "
                                                       "this replan (annulus R1..R2, sector mu)"}})
    m = run.metrics
    return {
        "type": "FeatureCollection",
        "name": run.run_dir.name,
        "metadata": {"title": run.title, "attribution": OSM_ATTRIBUTION if run.from_osm else None,
                     "crs": "WGS 84 lon/lat (RFC 7946)", "network": m.get("network"),
                     "projection": geo.proj_parameter, "net_offset": list(geo.offset), "slot_s": run.slot_s,
                     "in_zone_share": m.get("in_zone_share"), "slots": m.get("slots"),
                     "generator": "covert_sumo.export"},
        "features": features,
    }


def write_geojson(run: RunData, geo: NetGeo, path: Path) -> Path:
    write_text_atomic(path, json.dumps(geojson_dict(run, geo), ensure_ascii=False, allow_nan=False) + "\n")
    return path


def geo_fcd_text(fcd_path: Path) -> str:
    """SUMO geo FCD (x = lon, y = lat [deg]) from ``uav_fcd.xml`` (which has x/y [m] and lon/lat)."""
    out = ['<?xml version="1.0" encoding="UTF-8"?>', "<fcd-export>"]
    try:
        for event, element in ET.iterparse(str(fcd_path), events=("start", "end")):
            if event == "start" and element.tag == "timestep":
                out.append(f'    <timestep time={quoteattr(element.get("time", "0"))}>')
            elif event == "end" and element.tag == "timestep":
                out.append("    </timestep>")
                element.clear()
            elif event == "end" and element.tag == "vehicle":
                attrs = dict(element.attrib)
                if "lon" not in attrs or "lat" not in attrs:
                    raise InputFileError(f"{fcd_path}: vehicle without lon/lat; expected a geo-referenced run")
                attrs["x"], attrs["y"] = attrs.pop("lon"), attrs.pop("lat")
                out.append("        <vehicle " + " ".join(f"{k}={quoteattr(v)}" for k, v in attrs.items()) + "/>")
    except ET.ParseError as exc:
        raise InputFileError(f"{fcd_path}: not valid FCD XML ({exc})") from exc
    out.append("</fcd-export>")
    return "\n".join(out) + "\n"


def trace_exporter_path() -> Path | None:
    """SUMO's ``tools/traceExporter.py`` of the ``eclipse-sumo`` wheel, if present."""
    try:
        import sumo
    except ImportError:
        return None
    path = Path(sumo.SUMO_HOME) / "tools" / "traceExporter.py"
    return path if path.is_file() else None


def track_altitudes(run: RunData) -> tuple[dict[str, list[float]], bool] | None:
    """z [m] per observation of the ``target`` and the ``uav``, and whether the network has elevation.

    None when a z is missing. On a network without elevation (every target z is 0) the values
    are heights above the ground; with elevation (a DEM, the hill road) they are above sea level.
    """
    tracks = {role: [r.get(f"{role}_z") for r in run.rows] for role in ("target", "uav")}
    if not all(_finite(z) for zs in tracks.values() for z in zs):
        return None
    return tracks, any(z != 0.0 for z in tracks["target"])  # type: ignore[return-value]


def _fix_kml(path: Path, run: RunData) -> None:
    """Declare the ``gx`` namespace and give every coordinate its altitude (see :func:`track_altitudes`)."""
    text = path.read_text(encoding="utf-8")
    if "gx:" in text and "xmlns:gx" not in text:
        text = text.replace('<kml xmlns="http://www.opengis.net/kml/2.2">',
                            f'<kml xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="{KML_GX_NS}">', 1)
    altitudes = track_altitudes(run)
    if altitudes is not None:
        text = _kml_with_altitudes(text, *altitudes)
    write_text_atomic(path, text)


def _kml_with_altitudes(text: str, tracks: dict[str, list[float]], above_sea_level: bool) -> str:
    """Append z to each ``lon,lat`` line of the placemarks ``FCD <role>``; unchanged if the counts differ."""
    mode = "absolute" if above_sea_level else "relativeToGround"
    out, role, k, inside = [], None, 0, False
    for line in text.split("\n"):
        stripped = line.strip()
        if stripped.startswith("<name>FCD ") and stripped.endswith("</name>"):
            role, k = stripped[len("<name>FCD "):-len("</name>")], 0
        elif stripped == "<tessellate>1</tessellate>" and role in tracks:
            out.append(line)
            line = line.replace("<tessellate>1</tessellate>", f"<altitudeMode>{mode}</altitudeMode>")
        elif stripped == "<coordinates>":
            inside = True
        elif stripped == "</coordinates>":
            inside = False
            if role in tracks and k != len(tracks[role]):
                return text
        elif inside and role in tracks and stripped:
            if k >= len(tracks[role]):
                return text
            line = f"{line},{tracks[role][k]:.3f}"
            k += 1
        out.append(line)
    return "\n".join(out)


def _fix_gpx(path: Path, base: dt.datetime, run: RunData) -> None:
    ET.register_namespace("", GPX10_NS)
    tree = ET.parse(path)
    root = tree.getroot()
    new_root = ET.Element(f"{{{GPX10_NS}}}gpx", {"version": root.get("version", "1.0"),
                                                    "creator": "SUMO traceExporter.py via covert_sumo.export"})

    altitudes = track_altitudes(run)
    elevations = altitudes[0] if altitudes is not None and altitudes[1] else {}  # GPX ele: above sea level only
    counts = {trk.findtext("name"): len(trk.findall(".//trkpt")) for trk in root.iter("trk")}
    elevations = {role: zs for role, zs in elevations.items() if counts.get(role) == len(zs)}  # else no <ele>
    points: dict[str, int] = {}

    def copy(src: ET.Element, dst: ET.Element, track: str | None = None) -> None:
        for child in src:
            tag = child.tag if child.tag.startswith("{") else f"{{{GPX10_NS}}}{child.tag}"
            node = ET.SubElement(dst, tag, dict(child.attrib))
            if child.tag == "trk":
                track = child.findtext("name")
            if child.tag == "trkpt" and track in elevations:
                k = points[track] = points.get(track, -1) + 1
                ET.SubElement(node, f"{{{GPX10_NS}}}ele").text = f"{elevations[track][k]:.3f}"
            text = child.text
            if child.tag == "time" and text:
                try:
                    stamp = base + dt.timedelta(seconds=float(text))
                    text = stamp.strftime("%Y-%m-%dT%H:%M:%S") + (f".{stamp.microsecond // 1000:03d}" if
                                                                   stamp.microsecond else "") + "Z"
                except ValueError:
                    pass
            node.text = text
            node.tail = child.tail
            copy(child, node, track)

    copy(root, new_root)
    new_root.text = root.text
    ET.ElementTree(new_root).write(path, encoding="UTF-8", xml_declaration=True)  # path is a staging file


def write_trace_exports(run: RunData, kml_path: Path | None, gpx_path: Path | None) -> list[Path]:
    """KML/GPX of the geo FCD through SUMO's ``traceExporter.py`` (run with this Python)."""
    tool = trace_exporter_path()
    if tool is None:
        raise FileNotFoundError("SUMO tools/traceExporter.py not found (eclipse-sumo wheel without tools)")
    import sumo

    with tempfile.TemporaryDirectory(prefix="covert_sumo_export_") as work:
        geo_fcd = Path(work) / "fcd_geo.xml"
        geo_fcd.write_text(geo_fcd_text(run.run_dir / "uav_fcd.xml"), encoding="utf-8")
        args = [sys.executable, str(tool), "--fcd-input", str(geo_fcd)]
        staged: list[tuple[Path, Path]] = []
        for option, final in (("--kml-output", kml_path), ("--gpx-output", gpx_path)):
            if final is not None:
                tmp = Path(work) / final.name
                args += [option, str(tmp)]
                staged.append((tmp, final))
        env = dict(os.environ, SUMO_HOME=str(sumo.SUMO_HOME))
        try:
            result = subprocess.run(args, capture_output=True, text=True, env=env, check=False,
                                    timeout=TRACE_EXPORTER_TIMEOUT_S)
        except subprocess.TimeoutExpired as exc:
            raise RuntimeError(f"traceExporter.py did not finish within {TRACE_EXPORTER_TIMEOUT_S:.0f} s") from exc
        if result.returncode != 0 or not all(tmp.is_file() for tmp, _ in staged):
            detail = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["no output"]
            raise RuntimeError(f"traceExporter.py failed with exit code {result.returncode}: {detail[0][:300]}")
        written = (run.run_dir / "summary.json").stat().st_mtime
        base = dt.datetime.fromtimestamp(written, dt.UTC).replace(hour=0, minute=0, second=0, microsecond=0)
        for tmp, final in staged:
            if final.suffix == ".kml":
                _fix_kml(tmp, run)
            else:
                _fix_gpx(tmp, base, run)
        for tmp, final in staged:  # the work folder may be on another file system: copy, then rename
            copy_atomic(tmp, final)
    return [final for _, final in staged]


def _lane_shapes(net_path: Path, bounds: tuple[float, float, float, float]) -> list[list[float]]:
    """Non-internal lane polylines [m] (flattened x0,y0,x1,y1,..., 0.1 m) that touch ``bounds``."""
    import sumolib

    xmin, ymin, xmax, ymax = bounds
    net = sumolib.net.readNet(str(net_path))
    lanes = []
    for edge in net.getEdges(withInternal=False):
        for lane in edge.getLanes():
            shape = lane.getShape()
            xs, ys = [p[0] for p in shape], [p[1] for p in shape]
            if max(xs) < xmin or min(xs) > xmax or max(ys) < ymin or min(ys) > ymax:
                continue
            lanes.append([round(v, 1) for p in shape for v in (p[0], p[1])])
    return lanes


def _num(v: Any, digits: int = 3) -> float | None:
    return round(float(v), digits) if isinstance(v, float) and math.isfinite(v) else None


def replay_data(run: RunData, net_path: Path | None) -> dict[str, Any]:
    """The JSON embedded in ``replay.html``."""
    rows = run.rows
    pts = [(r["target_x"], r["target_y"]) for r in rows] + [(r["uav_x"], r["uav_y"]) for r in rows]
    r1, r2, mu = run.shape
    pad = r2 + 20.0
    xmin, xmax = min(p[0] for p in pts) - pad, max(p[0] for p in pts) + pad
    ymin, ymax = min(p[1] for p in pts) - pad, max(p[1] for p in pts) + pad
    lanes = _lane_shapes(net_path, (xmin - VIEW_MARGIN_M, ymin - VIEW_MARGIN_M, xmax + VIEW_MARGIN_M,
                                    ymax + VIEW_MARGIN_M)) if net_path is not None else []
    m = run.metrics
    attribution = OSM_ATTRIBUTION if run.from_osm else "synthetic road network (no map data)"
    return {
        "title": run.title, "run": run.run_dir.name, "attribution": attribution, "from_osm": run.from_osm,
        "slot_s": run.slot_s, "shape": {"r1": r1, "r2": r2, "mu": mu},
        "view": [round(xmin, 1), round(ymin, 1), round(xmax, 1), round(ymax, 1)],
        "lanes": lanes,
        "time": [r["time_s"] for r in rows],
        "target": [[_num(r["target_x"], 2), _num(r["target_y"], 2), _num(r["target_heading"], 4)] for r in rows],
        "uav": [[_num(r["uav_x"], 2), _num(r["uav_y"], 2), _num(r["uav_heading"], 4)] for r in rows],
        "in_zone": [bool(r.get("in_zone")) for r in rows],
        "out_cause": [r.get("out_cause") or "" for r in rows],
        "phase": [r.get("phase") or "" for r in rows],
        "replan": [r.get("replan_reason") or "" for r in rows],
        "metrics": {"kappa": [_num(r.get("disguise")) for r in rows],
                    "d": [_num(r.get("d")) for r in rows],
                    "nu": [_num(r.get("uav_speed")) for r in rows],
                    "h": [_num(r["uav_z"] - r["target_z"]) if _finite(r.get("uav_z"), r.get("target_z")) else None
                          for r in rows]},
        "summary": {k: m.get(k) for k in ("slots", "approach_slots", "in_zone_share", "mean_speed",
                                          "mean_disguise", "mean_abs_dd", "mean_abs_dalpha", "end_reason")},
    }


def replay_html(run: RunData, net_path: Path | None) -> str:
    """The self-contained HTML replay page of a run."""
    data = json.dumps(replay_data(run, net_path), ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    data = data.replace("</", "<\\/").replace("<!--", "<\\!--")
    title = run.title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    page = (_HTML_TEMPLATE.replace("@@TARGET@@", TARGET_COLOUR).replace("@@UAV@@", UAV_COLOUR)
            .replace("@@ZONE@@", ZONE_COLOUR).replace("@@TITLE@@", title))
    return page.replace("@@DATA@@", data)


def export_report(run_dir: str | os.PathLike[str], net_path: str | os.PathLike[str] | None = None, *,
                  formats: tuple[str, ...] | list[str] = FORMATS,
                  out_dir: str | os.PathLike[str] | None = None) -> ExportReport:
    """Export a run folder; returns the files written and the formats skipped with the reason.

    Parameters
    ----------
    run_dir : path-like
        Folder written by ``covert-sumo run``.
    net_path : path-like, optional
        The run's ``.net.xml`` (default: the network recorded in ``summary.json``).
    formats : sequence of {"geojson", "kml", "gpx", "html"}
        What to write (default all).
    out_dir : path-like, optional
        Output folder (default ``run_dir``).
    """
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise ConfigError(f"formats={list(formats)!r}: accepted are {', '.join(FORMATS)}")
    run = read_run(run_dir)
    net = resolve_net(run, net_path)
    out = Path(out_dir) if out_dir is not None else run.run_dir
    check_output_dir(out, "out_dir" if out_dir is not None else "run folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output folder ({exc.strerror or exc}); expected a folder "
                          "path you can write to") from None
    report = ExportReport()
    geo_formats = [f for f in formats if f in ("geojson", "kml", "gpx")]
    geo = net_geo(net) if geo_formats else None
    has_lonlat = any(_finite(r.get("uav_lon"), r.get("uav_lat")) for r in run.rows)
    if geo_formats and (geo is None or not has_lonlat):
        for f in geo_formats:
            report.skipped[f] = (f"{net.name} has no geo projection (projParameter '!'), so there is no lon/lat; "
                                 "geo formats need an OSM-based network")
        geo_formats = []
    if "geojson" in geo_formats:
        assert geo is not None
        report.written.append(write_geojson(run, geo, out / FILE_NAMES["geojson"]))
    trace = [f for f in geo_formats if f in ("kml", "gpx")]
    if trace:
        if trace_exporter_path() is None:
            for f in trace:
                report.skipped[f] = "SUMO tools/traceExporter.py not found"
        else:
            report.written += write_trace_exports(run, out / FILE_NAMES["kml"] if "kml" in trace else None,
                                                  out / FILE_NAMES["gpx"] if "gpx" in trace else None)
    if "html" in formats:
        path = out / FILE_NAMES["html"]
        write_text_atomic(path, replay_html(run, net))
        report.written.append(path)
    return report


def export_run(run_dir: str | os.PathLike[str], net_path: str | os.PathLike[str] | None = None, *,
               formats: tuple[str, ...] | list[str] = FORMATS,
               out_dir: str | os.PathLike[str] | None = None) -> list[Path]:
    """Export a run folder to GeoJSON, KML, GPX and the HTML replay; returns the files written.

    Formats that cannot be made (no geo projection, no SUMO tools) are left out; use
    :func:`export_report` to learn why.
    """
    return export_report(run_dir, net_path, formats=formats, out_dir=out_dir).written


def _formats_arg(text: str) -> list[str]:
    values = [v.strip().lower() for v in text.split(",") if v.strip()]
    bad = [v for v in values if v not in FORMATS]
    if bad or not values:
        raise argparse.ArgumentTypeError(f"{text!r}: accepted are comma-separated {', '.join(FORMATS)}")
    return values


def add_export_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``covert-sumo export RUN_DIR``."""
    parser.add_argument("run_dir", metavar="RUN_DIR", help="folder written by `covert-sumo run` (results/<run>)")
    parser.add_argument("--net", metavar="FILE", help="the run's .net.xml (default: the network in summary.json)")
    parser.add_argument("--formats", type=_formats_arg, default=list(FORMATS), metavar="LIST",
                        help=f"comma-separated subset of {','.join(FORMATS)} (default all)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default RUN_DIR)")


def export_command(args: argparse.Namespace) -> int:
    """Run the export of parsed ``export`` arguments, print what was written and skipped; returns 0."""
    report = export_report(args.run_dir, args.net, formats=args.formats, out_dir=args.out)
    for path in report.written:
        print(f"wrote {path}")
    for fmt, reason in report.skipped.items():
        print(f"skipped {fmt}: {reason}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point (``python -m covert_sumo.export RUN_DIR``)."""
    parser = argparse.ArgumentParser(prog="covert-sumo export", description=__doc__.splitlines()[0])
    add_export_arguments(parser)
    return export_command(parser.parse_args(argv))


_HTML_TEMPLATE = r"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>covert_sumo replay: @@TITLE@@</title>
<script>
window.__replayErrors = [];
window.__replayReport = function (message) {
  if (message !== undefined) window.__replayErrors.push(String(message));
  var s = document.getElementById("status");
  if (s) { s.dataset.errors = String(window.__replayErrors.length); s.textContent = window.__replayErrors.join("\n"); }
};
window.addEventListener("error", function (e) { window.__replayReport(e.message || e); });
window.addEventListener("unhandledrejection", function (e) { window.__replayReport("rejection: " + e.reason); });
(function () { var orig = console.error; console.error = function () {
  window.__replayReport(Array.prototype.join.call(arguments, " ")); return orig.apply(console, arguments); }; })();
</script>
<style>
  body { font: 13px/1.35 system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0; color: #222; background: #fafafa; }
  header { padding: 6px 12px; background: #fff; border-bottom: 1px solid #ddd; }
  header h1 { font-size: 15px; margin: 0; }
  #controls { display: flex; gap: 10px; align-items: center; padding: 6px 12px; background: #fff; border-bottom: 1px solid #ddd; }
  #slider { flex: 1; }
  #info { font-variant-numeric: tabular-nums; min-width: 28em; }
  #mapwrap { position: relative; background: #fff; }
  #map { display: block; width: 100%; height: 56vh; }
  #attribution { position: absolute; right: 6px; bottom: 4px; font-size: 11px; background: rgba(255,255,255,.8); padding: 1px 4px; }
  #legend { position: absolute; left: 8px; top: 6px; font-size: 12px; background: rgba(255,255,255,.85); padding: 3px 6px; }
  .sw { display: inline-block; width: 14px; height: 4px; vertical-align: middle; margin: 0 3px 0 8px; }
  #charts { display: grid; grid-template-columns: repeat(4, 1fr); gap: 6px; padding: 6px 12px; }
  .chart { background: #fff; border: 1px solid #ddd; }
  .chart svg { display: block; width: 100%; height: 130px; }
  .chart .label { font-size: 12px; padding: 2px 6px; }
  .lane { fill: none; stroke: #bbb; stroke-linecap: round; stroke-linejoin: round; }
  button { font: inherit; min-width: 5em; }
</style>
</head>
<body>
<header><h1>@@TITLE@@</h1></header>
<div id="controls">
  <button id="play" type="button">Play</button>
  <select id="speed" aria-label="speed"><option value="1">1x</option><option value="4" selected>4x</option><option value="10">10x</option></select>
  <input id="slider" type="range" min="0" max="0" value="0" step="1" aria-label="time">
  <span id="info"></span>
</div>
<div id="mapwrap">
  <svg id="map" xmlns="http://www.w3.org/2000/svg" preserveAspectRatio="xMidYMid meet">
    <g id="world">
      <g id="lanes"></g>
      <polyline id="target-track" fill="none" stroke="@@TARGET@@" stroke-opacity="0.35" stroke-linejoin="round"></polyline>
      <polyline id="uav-track" fill="none" stroke="@@UAV@@" stroke-opacity="0.35" stroke-linejoin="round"></polyline>
      <path id="zone" fill="@@ZONE@@" fill-opacity="0.22" stroke="@@ZONE@@"></path>
      <polyline id="target-trail" fill="none" stroke="@@TARGET@@" stroke-linejoin="round"></polyline>
      <polyline id="uav-trail" fill="none" stroke="@@UAV@@" stroke-linejoin="round"></polyline>
      <line id="sight" stroke="#555" stroke-dasharray="4 3"></line>
      <g id="target-marker"><circle id="target-dot" fill="@@TARGET@@" stroke="#fff"></circle><line id="target-head" stroke="@@TARGET@@"></line></g>
      <g id="uav-marker"><circle id="uav-dot" fill="@@UAV@@" stroke="#fff"></circle><line id="uav-head" stroke="@@UAV@@"></line></g>
    </g>
  </svg>
  <div id="legend"><span class="sw" style="background:@@TARGET@@"></span>target<span class="sw" style="background:@@UAV@@"></span>UAV<span class="sw" style="background:@@ZONE@@;opacity:.5"></span>zone &Phi;(q[k])<span class="sw" style="background:#ff7f0e;opacity:.5"></span>UAV out of zone</div>
  <div id="attribution"></div>
</div>
<div id="charts">
  <div class="chart"><div class="label" id="label-kappa"></div><svg id="chart-kappa" xmlns="http://www.w3.org/2000/svg"></svg></div>
  <div class="chart"><div class="label" id="label-d"></div><svg id="chart-d" xmlns="http://www.w3.org/2000/svg"></svg></div>
  <div class="chart"><div class="label" id="label-nu"></div><svg id="chart-nu" xmlns="http://www.w3.org/2000/svg"></svg></div>
  <div class="chart"><div class="label" id="label-h"></div><svg id="chart-h" xmlns="http://www.w3.org/2000/svg"></svg></div>
</div>
<output id="status" data-ready="0" data-errors="0" hidden></output>
<script type="application/json" id="replay-data">@@DATA@@</script>
<script>
"use strict";
(function () {
  var D = JSON.parse(document.getElementById("replay-data").textContent);
  var SVGNS = "http://www.w3.org/2000/svg";
  var K = D.time.length - 1;
  var $ = function (id) { return document.getElementById(id); };
  var view = D.view, w = view[2] - view[0], h = view[3] - view[1];
  // world y points up; SVG y points down: flip inside the world group
  $("map").setAttribute("viewBox", [view[0], -view[3], w, h].join(" "));
  var rect = $("map").getBoundingClientRect();  // metres per screen pixel, for stroke widths and markers
  var scale = rect.width > 0 && rect.height > 0 ? Math.max(w / rect.width, h / rect.height) : Math.max(w, h) / 900;
  $("world").setAttribute("transform", "scale(1,-1)");
  $("attribution").textContent = D.attribution;
  var lanes = $("lanes");
  D.lanes.forEach(function (flat) {
    var pts = [];
    for (var i = 0; i + 1 < flat.length; i += 2) pts.push(flat[i] + "," + flat[i + 1]);
    var pl = document.createElementNS(SVGNS, "polyline");
    pl.setAttribute("points", pts.join(" "));
    pl.setAttribute("class", "lane");
    pl.setAttribute("stroke-width", (2.2 * scale).toFixed(2));
    lanes.appendChild(pl);
  });
  function ptsOf(track, upto) {
    var out = [];
    for (var i = 0; i <= upto && i < track.length; i++) if (track[i][0] !== null) out.push(track[i][0] + "," + track[i][1]);
    return out.join(" ");
  }
  $("target-track").setAttribute("points", ptsOf(D.target, K));
  $("uav-track").setAttribute("points", ptsOf(D.uav, K));
  ["target-track", "uav-track"].forEach(function (id) { $(id).setAttribute("stroke-width", (2 * scale).toFixed(2)); });
  ["target-trail", "uav-trail"].forEach(function (id) { $(id).setAttribute("stroke-width", (3.5 * scale).toFixed(2)); });
  $("zone").setAttribute("stroke-width", (1 * scale).toFixed(2));
  $("sight").setAttribute("stroke-width", (1 * scale).toFixed(2));
  ["target-dot", "uav-dot"].forEach(function (id) {
    $(id).setAttribute("r", (7 * scale).toFixed(2)); $(id).setAttribute("stroke-width", (1.5 * scale).toFixed(2)); });
  ["target-head", "uav-head"].forEach(function (id) { $(id).setAttribute("stroke-width", (2.5 * scale).toFixed(2)); });

  function zonePath(q) {
    var r1 = D.shape.r1, r2 = D.shape.r2, mu = D.shape.mu, axis = q[2] + Math.PI, n = 24, d = [];
    for (var i = 0; i < n; i++) { var a = axis - mu / 2 + mu * i / (n - 1);
      d.push((i ? "L" : "M") + (q[0] + r2 * Math.cos(a)).toFixed(2) + "," + (q[1] + r2 * Math.sin(a)).toFixed(2)); }
    for (var j = n - 1; j >= 0; j--) { var b = axis - mu / 2 + mu * j / (n - 1);
      d.push("L" + (q[0] + r1 * Math.cos(b)).toFixed(2) + "," + (q[1] + r1 * Math.sin(b)).toFixed(2)); }
    return d.join(" ") + " Z";
  }
  function place(prefix, p) {
    var dot = $(prefix + "-dot"), head = $(prefix + "-head"), len = 16 * scale;
    dot.setAttribute("cx", p[0]); dot.setAttribute("cy", p[1]);
    head.setAttribute("x1", p[0]); head.setAttribute("y1", p[1]);
    head.setAttribute("x2", (p[0] + len * Math.cos(p[2])).toFixed(2));
    head.setAttribute("y2", (p[1] + len * Math.sin(p[2])).toFixed(2));
  }

  var charts = [["kappa", "\u03ba disguise", ""], ["d", "d distance", " m"], ["nu", "\u03bd UAV speed", " m/s"],
                ["h", "UAV height above the target", " m"]];
  var CW = 400, CH = 130, PAD = 30;
  function chart(key) {
    var svg = $("chart-" + key), vals = D.metrics[key];
    svg.setAttribute("viewBox", "0 0 " + CW + " " + CH);
    svg.setAttribute("preserveAspectRatio", "none");
    var finite = vals.filter(function (v) { return v !== null; });
    var lo = Math.min.apply(null, finite.concat([0])), hi = Math.max.apply(null, finite.concat([1e-9]));
    var x = function (k) { return PAD + (CW - PAD - 6) * (K ? k / K : 0); };
    var y = function (v) { return CH - 16 - (CH - 26) * (v - lo) / (hi - lo || 1); };
    var pts = [];
    vals.forEach(function (v, k) { if (v !== null) pts.push(x(k).toFixed(1) + "," + y(v).toFixed(1)); });
    svg.innerHTML = "";
    var add = function (tag, attrs, text) { var e = document.createElementNS(SVGNS, tag);
      for (var a in attrs) e.setAttribute(a, attrs[a]); if (text !== undefined) e.textContent = text; svg.appendChild(e); return e; };
    add("line", {x1: PAD, y1: CH - 16, x2: CW - 6, y2: CH - 16, stroke: "#999"});
    add("line", {x1: PAD, y1: 10, x2: PAD, y2: CH - 16, stroke: "#999"});
    add("text", {x: 2, y: 14, "font-size": 10, fill: "#555"}, hi.toFixed(1));
    add("text", {x: 2, y: CH - 16, "font-size": 10, fill: "#555"}, lo.toFixed(1));
    add("text", {x: CW - 6, y: CH - 3, "font-size": 10, fill: "#555", "text-anchor": "end"}, "slot " + K);
    add("polyline", {points: pts.join(" "), fill: "none", stroke: key === "nu" ? "@@UAV@@" : "#444", "stroke-width": 1.4});
    return {cursor: add("line", {x1: PAD, y1: 8, x2: PAD, y2: CH - 16, stroke: "@@TARGET@@", "stroke-width": 1.2}), x: x};
  }
  var cursors = {};
  charts.forEach(function (c) { cursors[c[0]] = chart(c[0]); });

  var slider = $("slider"), status = $("status");
  slider.max = String(K);
  function fmt(v, unit) { return v === null || v === undefined ? "\u2013" : v.toFixed(2) + unit; }
  function show(k) {
    k = Math.max(0, Math.min(K, Math.round(k)));
    slider.value = String(k);
    var q = D.target[k], u = D.uav[k];
    place("target", q); place("uav", u);
    $("target-trail").setAttribute("points", ptsOf(D.target, k));
    $("uav-trail").setAttribute("points", ptsOf(D.uav, k));
    var zone = $("zone");
    zone.setAttribute("d", zonePath(q));
    zone.setAttribute("fill", D.in_zone[k] ? "@@ZONE@@" : "#ff7f0e");
    var s = $("sight"); s.setAttribute("x1", q[0]); s.setAttribute("y1", q[1]); s.setAttribute("x2", u[0]); s.setAttribute("y2", u[1]);
    charts.forEach(function (c) { var xx = cursors[c[0]].x(k).toFixed(1);
      cursors[c[0]].cursor.setAttribute("x1", xx); cursors[c[0]].cursor.setAttribute("x2", xx);
      $("label-" + c[0]).textContent = c[1] + ": " + fmt(D.metrics[c[0]][k], c[2]); });
    $("info").textContent = "t = " + D.time[k].toFixed(1) + " s, slot " + k + "/" + K + ", " +
      (D.phase[k] || "end") + ", " + (D.in_zone[k] ? "in zone" : "out of zone" + (D.out_cause[k] ? " (" + D.out_cause[k] + ")" : "")) +
      (D.replan[k] ? ", replan: " + D.replan[k] : "");
    status.dataset.slot = String(k);
    status.dataset.target = q[0] + "," + q[1];
    status.dataset.uav = u[0] + "," + u[1];
  }
  var timer = null;
  function stop() { if (timer !== null) { clearInterval(timer); timer = null; } $("play").textContent = "Play"; }
  function play() {
    if (Number(slider.value) >= K) show(0);
    stop();
    $("play").textContent = "Pause";
    timer = setInterval(function () {
      var k = Number(slider.value) + 1;
      show(k);
      if (k >= K) stop();
    }, 1000 * D.slot_s / Number($("speed").value));
  }
  $("play").addEventListener("click", function () { if (timer === null) play(); else stop(); });
  $("speed").addEventListener("change", function () { if (timer !== null) play(); });
  slider.addEventListener("input", function () { stop(); show(Number(slider.value)); });
  function fromHash() {
    var h = location.hash.replace(/^#/, ""), params = {};
    h.split("&").forEach(function (kv) { var p = kv.split("="); if (p[0]) params[p[0]] = p.length > 1 ? p[1] : ""; });
    if (params.t !== undefined && !isNaN(Number(params.t))) { stop(); show(Number(params.t)); }
    if (params.play !== undefined) play();
  }
  window.addEventListener("hashchange", fromHash);
  show(0);
  fromHash();
  status.dataset.ready = "1";
  window.__replayReport();
})();
</script>
<script>window.__replayReport();</script>
</body>
</html>
"""


if __name__ == "__main__":
    raise SystemExit(main())
