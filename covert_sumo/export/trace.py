"""KML and GPX of a run through SUMO's own ``tools/traceExporter.py``, and the fix-ups its output needs.

From ``uav_fcd.xml`` (x/y [m] and lon/lat) a geo FCD file is made (x = lon, y = lat, as ``sumo
--fcd-output.geo`` writes it) and given to ``traceExporter.py --fcd-input .. --kml-output ..
--gpx-output ..`` (run with this Python). Afterwards the KML gets the ``gx`` namespace
declaration its ``gx:labelVisibility`` needs, and the GPX the GPX 1.0 namespace, a creator and
ISO 8601 times (SUMO writes seconds; the base date is midnight UTC of the day the run was
written). Both get the altitude z of ``steps.csv``: KML coordinates ``lon,lat,z`` with
``altitudeMode`` ``relativeToGround`` on networks without elevation (z is then the height above
the ground: the UAV flies at h) and ``absolute`` on networks with elevation (built with a DEM),
where GPX trackpoints also get ``<ele>``.
"""

from __future__ import annotations

import datetime as dt
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.sax.saxutils import quoteattr

from covert_sumo.atomic import copy_atomic, write_text_atomic
from covert_sumo.errors import InputFileError
from covert_sumo.export.source import track_altitudes
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import FCD_XML, SUMMARY_JSON

TRACE_EXPORTER_TIMEOUT_S = 120.0
KML_GX_NS = "http://www.google.com/kml/ext/2.2"
GPX10_NS = "http://www.topografix.com/GPX/1/0"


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
    """GPX 1.0 namespace, a creator, ISO 8601 times from ``base`` and, above sea level, ``<ele>``."""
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
        geo_fcd.write_text(geo_fcd_text(run.folder / FCD_XML), encoding="utf-8")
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
        written = (run.folder / SUMMARY_JSON).stat().st_mtime
        base = dt.datetime.fromtimestamp(written, dt.UTC).replace(hour=0, minute=0, second=0, microsecond=0)
        for tmp, final in staged:
            if final.suffix == ".kml":
                _fix_kml(tmp, run)
            else:
                _fix_gpx(tmp, base, run)
        for tmp, final in staged:  # the work folder may be on another file system: copy, then rename
            copy_atomic(tmp, final)
    return [final for _, final in staged]
