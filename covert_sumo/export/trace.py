"""GPX of a run through SUMO's own ``tools/traceExporter.py``, and the fix-ups its output needs.

The geo FCD of the run (:mod:`covert_sumo.export.fcd`: x = lon, y = lat, as ``sumo
--fcd-output.geo`` writes it) goes to ``traceExporter.py --fcd-input .. --gpx-output ..`` (run
with this Python). Afterwards the GPX gets the GPX 1.0 namespace, a creator and ISO 8601 times
(SUMO writes seconds; SUMO time 0 is the mission start time, :mod:`covert_sumo.export.clock`)
and, on networks with elevation (built with a DEM), ``<ele>`` [m above sea level] from the z of
``steps.csv``. A team's run gives a track per UAV and target (the geo FCD has them all as vehicles);
the ``<ele>`` of its other UAVs and targets is their own z (``team.csv``, ``targets.csv``).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import cast

from covert_sumo.atomic import copy_atomic
from covert_sumo.export.clock import iso_time, start_time
from covert_sumo.export.fcd import geo_fcd_text
from covert_sumo.export.georef import NetGeo
from covert_sumo.export.source import track_altitudes, vehicles
from covert_sumo.export.style import is_finite
from covert_sumo.results.reader import RunData

TRACE_EXPORTER_TIMEOUT_S = 120.0
GPX10_NS = "http://www.topografix.com/GPX/1/0"


def trace_exporter_path() -> Path | None:
    """SUMO's ``tools/traceExporter.py`` of the ``eclipse-sumo`` wheel, if present."""
    try:
        import sumo
    except ImportError:
        return None
    path = Path(sumo.SUMO_HOME) / "tools" / "traceExporter.py"
    return path if path.is_file() else None


def _fix_gpx(path: Path, base: dt.datetime, run: RunData, geo: NetGeo | None) -> None:
    """GPX 1.0 namespace, a creator, ISO 8601 times from ``base`` and, above sea level, ``<ele>``."""
    ET.register_namespace("", GPX10_NS)
    tree = ET.parse(path)
    root = tree.getroot()
    new_root = ET.Element(f"{{{GPX10_NS}}}gpx", {"version": root.get("version", "1.0"),
                                                    "creator": "SUMO traceExporter.py via covert_sumo.export"})

    altitudes = track_altitudes(run)
    elevations: dict[str, list[float]] = {}  # GPX ele: above sea level only
    if altitudes is not None and altitudes[1]:
        for v in vehicles(run, geo):
            zs = [r.get(f"{v.role}_z") for r in v.located()]
            if all(is_finite(z) for z in zs):
                elevations[v.id] = cast(list[float], zs)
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
                with contextlib.suppress(ValueError):  # not seconds: kept as it is
                    text = iso_time(base, float(text))
            node.text = text
            node.tail = child.tail
            copy(child, node, track)

    copy(root, new_root)
    new_root.text = root.text
    ET.ElementTree(new_root).write(path, encoding="UTF-8", xml_declaration=True)  # path is a staging file


def write_gpx(run: RunData, gpx_path: Path, geo: NetGeo | None = None) -> Path:
    """GPX of the run's geo FCD through SUMO's ``traceExporter.py`` (run with this Python); returns ``gpx_path``."""
    tool = trace_exporter_path()
    if tool is None:
        raise FileNotFoundError("SUMO tools/traceExporter.py not found (eclipse-sumo wheel without tools)")
    import sumo

    with tempfile.TemporaryDirectory(prefix="covert_sumo_export_") as work:
        geo_fcd = Path(work) / "fcd_geo.xml"
        geo_fcd.write_text(geo_fcd_text(run, geo), encoding="utf-8")
        tmp = Path(work) / gpx_path.name
        args = [sys.executable, str(tool), "--fcd-input", str(geo_fcd), "--gpx-output", str(tmp)]
        env = dict(os.environ, SUMO_HOME=str(sumo.SUMO_HOME))
        try:
            result = subprocess.run(args, capture_output=True, text=True, env=env, check=False,
                                    timeout=TRACE_EXPORTER_TIMEOUT_S)
        except subprocess.TimeoutExpired as exc:
            raise RuntimeError(f"traceExporter.py did not finish within {TRACE_EXPORTER_TIMEOUT_S:.0f} s") from exc
        if result.returncode != 0 or not tmp.is_file():
            detail = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["no output"]
            raise RuntimeError(f"traceExporter.py failed with exit code {result.returncode}: {detail[0][:300]}")
        _fix_gpx(tmp, start_time(run), run, geo)
        copy_atomic(tmp, gpx_path)  # the work folder may be on another file system: copy, then rename
    return gpx_path
