"""KML 2.2 of a run for Google Earth: every vehicle's track as a time-stamped ``gx:Track``, and the zone at each replan.

Valid against the OGC KML 2.2 schema with Google's ``gx`` extension (``kml22gx.xsd``). The
Document opens looking down on the tracks (a ``LookAt``), has one shared style per vehicle
(:mod:`covert_sumo.export.style`: the target, the UAV and the zone have the colours of every other
output; a team's targets j and UAVs i each their own, styles ``target``, ``uav``, ``target1``,
``uav1``, ...) and two named folders:

- ``Tracks``: one Placemark per vehicle (the target and the UAV; a team's every target, then
  every UAV, :func:`covert_sumo.export.source.vehicles`) with a ``gx:Track``, a ``<when>`` (ISO
  8601, see :mod:`covert_sumo.export.clock`) and a ``gx:coord`` ``lon lat z`` per observation, so
  Google Earth's time slider moves them all. z [m] is the height above the ground (``relativeToGround``)
  on networks without elevation (the UAV flies at h) and above sea level (``absolute``) on
  networks built with a DEM (a team's other members: their z in ``team.csv``/``targets.csv``); a
  track without a z (a folder written before those columns) is clamped to the ground. Each track also
  carries per-point data (``gx:SimpleArrayData`` of the Document's ``Schema``, which Google
  Earth's elevation profile plots): the speed [m/s] of both, d [m] and κ for the UAV.
- ``Zones``: the nominal zone Φ(q[k]) of each replan (:mod:`covert_sumo.export.zone_rings`) as a
  Polygon on the ground, with a ``TimeSpan`` from its replan to the next one. A team's run has
  every target j's zones (at the replans of the UAV assigned to it, until j's next or until no UAV is
  assigned to j), Placemarks
  ``target1-zone-5``, ... in the target's colour (styles ``target-zone``, ``target1-zone``, ...) with
  ``ExtendedData`` ``target``, ``uav``, ``replan_reason`` and ``uav_in_zone``.
"""

from __future__ import annotations

import datetime as dt
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import cast

from covert_sumo.atomic import write_text_atomic
from covert_sumo.export.clock import iso_time, start_time
from covert_sumo.export.georef import NetGeo
from covert_sumo.export.source import Vehicle, track_altitudes, vehicles
from covert_sumo.export.style import ZONE_COLOUR, is_finite, kml_colour
from covert_sumo.export.zone_rings import ZoneRing, zone_rings
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import OSM_ATTRIBUTION, vehicle_id
from covert_sumo.results.table import StepRow

KML_NS = "http://www.opengis.net/kml/2.2"
KML_GX_NS = "http://www.google.com/kml/ext/2.2"
LINE_WIDTHS_PX = {"target": 3.0, "uav": 2.0}
ZONE_FILL_OPACITY = 0.25
METRES_PER_DEG = 111_320.0  # of latitude; of longitude times cos(latitude): enough to frame the view
VIEW_RANGE_FACTOR = 1.5  # the LookAt's range [m] per m of the tracks' extent
MIN_VIEW_RANGE_M = 300.0
TRACK_SCHEMA_ID = "track-data"
# per-point data of the tracks: field -> (display name, steps.csv column of each role that has it)
TRACK_FIELDS = {"speed_mps": ("speed [m/s]", {"target": "target_speed", "uav": "uav_speed"}),
                "d_m": ("distance d to the target [m]", {"uav": "d"}),
                "kappa": ("disguise kappa", {"uav": "disguise"})}


def _k(tag: str) -> str:
    return f"{{{KML_NS}}}{tag}"


def _gx(tag: str) -> str:
    return f"{{{KML_GX_NS}}}{tag}"


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    node = ET.SubElement(parent, tag)
    if text is not None:
        node.text = text
    return node


def _zone_style(target: int | None) -> str:
    """A zone's style id: ``zone`` (a single UAV's run), a team's per target ``target-zone``, ``target1-zone``, ..."""
    return "zone" if target is None else f"{vehicle_id('target', target)}-zone"


def _shared(doc: ET.Element, fleet: list[Vehicle]) -> None:
    """The Document's styles (one per vehicle, the zone's or a team's per target) and the tracks' per-point schema."""
    for vehicle in fleet:
        style = _sub(doc, _k("Style"))
        style.set("id", vehicle.id)
        icon = _sub(style, _k("IconStyle"))
        _sub(icon, _k("color"), kml_colour(vehicle.colour))
        line = _sub(style, _k("LineStyle"))
        _sub(line, _k("color"), kml_colour(vehicle.colour))
        _sub(line, _k("width"), f"{LINE_WIDTHS_PX[vehicle.role]:g}")
    zone_colours = ({_zone_style(v.index): v.colour for v in fleet if v.role == "target"} if fleet[0].team
                    else {_zone_style(None): ZONE_COLOUR})
    for style_id, colour in zone_colours.items():
        style = _sub(doc, _k("Style"))
        style.set("id", style_id)
        line = _sub(style, _k("LineStyle"))
        _sub(line, _k("color"), kml_colour(colour))
        _sub(line, _k("width"), "1.5")
        _sub(_sub(style, _k("PolyStyle")), _k("color"), kml_colour(colour, ZONE_FILL_OPACITY))
    schema = _sub(doc, _k("Schema"))
    schema.set("id", TRACK_SCHEMA_ID)
    schema.set("name", TRACK_SCHEMA_ID)
    for name, (label, _) in TRACK_FIELDS.items():
        field = _sub(schema, _gx("SimpleArrayField"))
        field.set("name", name)
        field.set("type", "float")
        _sub(field, _k("displayName"), label)


def _track_data(track: ET.Element, role: str, rows: list[StepRow]) -> None:
    """The per-point values of :data:`TRACK_FIELDS` of ``role`` (empty where ``steps.csv`` has none)."""
    data = _sub(_sub(track, _k("ExtendedData")), _k("SchemaData"))
    data.set("schemaUrl", f"#{TRACK_SCHEMA_ID}")
    for name, (_, columns) in TRACK_FIELDS.items():
        if role not in columns:
            continue
        array = _sub(data, _gx("SimpleArrayData"))
        array.set("name", name)
        for r in rows:
            value = r.get(columns[role])
            _sub(array, _gx("value"), f"{value:.6g}" if is_finite(value) else "")


def _look_at(doc: ET.Element, fleet: list[Vehicle]) -> None:
    """A ``LookAt`` straight down on the middle of the tracks, from far enough to see them whole."""
    points = [(cast(float, r[f"{v.role}_lon"]), cast(float, r[f"{v.role}_lat"])) for v in fleet for r in v.located()]
    if not points:
        return
    lons, lats = [p[0] for p in points], [p[1] for p in points]
    lon, lat = (min(lons) + max(lons)) / 2.0, (min(lats) + max(lats)) / 2.0
    extent_m = max((max(lons) - min(lons)) * math.cos(math.radians(lat)), max(lats) - min(lats)) * METRES_PER_DEG
    view = _sub(doc, _k("LookAt"))
    _sub(view, _k("longitude"), f"{lon:.7f}")
    _sub(view, _k("latitude"), f"{lat:.7f}")
    _sub(view, _k("range"), f"{max(VIEW_RANGE_FACTOR * extent_m, MIN_VIEW_RANGE_M):.0f}")


def kml_element(run: RunData, geo: NetGeo) -> ET.Element:
    """The ``<kml>`` element of a run (see the module docstring)."""
    start = start_time(run)
    fleet = vehicles(run, geo)
    altitudes = track_altitudes(run)
    mode = None if altitudes is None else ("absolute" if altitudes[1] else "relativeToGround")
    root = ET.Element(_k("kml"))
    doc = _sub(root, _k("Document"))
    _sub(doc, _k("name"), run.folder.name)
    _sub(doc, _k("open"), "1")
    notes = [run.title, f"SUMO time 0 = {iso_time(start, 0.0)}"]
    _sub(doc, _k("description"), "\n".join(notes + ([OSM_ATTRIBUTION] if run.from_osm else [])))
    _look_at(doc, fleet)
    _shared(doc, fleet)
    tracks = _sub(doc, _k("Folder"))
    _sub(tracks, _k("name"), "Tracks")
    _sub(tracks, _k("open"), "1")
    for vehicle in fleet:
        role, kept = vehicle.role, vehicle.located()
        mark = _sub(tracks, _k("Placemark"))
        mark.set("id", f"{vehicle.id}-track")
        _sub(mark, _k("name"), vehicle.name)
        _sub(mark, _k("styleUrl"), f"#{vehicle.id}")
        track = _sub(mark, _gx("Track"))
        with_z = mode is not None and all(is_finite(r.get(f"{role}_z")) for r in kept)
        if with_z:
            _sub(track, _k("altitudeMode"), mode)
        for r in kept:
            _sub(track, _k("when"), iso_time(start, cast(float, r["time_s"])))
        for r in kept:
            z = cast(float, r[f"{role}_z"]) if with_z else 0.0
            _sub(track, _gx("coord"), f"{r[f'{role}_lon']!r} {r[f'{role}_lat']!r} {z:.3f}")
        _track_data(track, role, kept)
    _zones(doc, zone_rings(run, geo), start, fleet[0].team)
    ET.indent(root, space=" ")
    return root


def _zones(doc: ET.Element, zones: list[ZoneRing], start: dt.datetime, team: bool) -> None:
    """The ``Zones`` folder: a Polygon with a ``TimeSpan`` per zone; a team's names its target and UAV."""
    folder = _sub(doc, _k("Folder"))
    _sub(folder, _k("name"), "Zones")
    _sub(folder, _k("description"), "nominal zone Phi(q[k]) behind the measured target at each replan "
                                    + ("of the UAV assigned to it (annulus R1..R2, sector mu), in the target's "
                                       "colour, shown until that target's next one or until no UAV is assigned "
                                       "to it" if team else
                                       "(annulus R1..R2, sector mu), shown until the next replan"))
    for zone in zones:
        inside = "unknown" if zone.uav_in_zone is None else zone.uav_in_zone
        mark = _sub(folder, _k("Placemark"))
        if zone.target is None:
            mark.set("id", f"zone-{zone.slot}")
            _sub(mark, _k("name"), f"zone at slot {zone.slot}")
            _sub(mark, _k("description"), f"replan reason: {zone.replan_reason or 'none'}; UAV in zone: {inside}")
        else:
            mark.set("id", f"{_zone_style(zone.target)}-{zone.slot}")
            _sub(mark, _k("name"), f"target {zone.target} zone at slot {zone.slot}")
            _sub(mark, _k("description"), f"target {zone.target}, assigned UAV {zone.uav}; replan reason: "
                                          f"{zone.replan_reason or 'none'}; UAV {zone.uav} in zone: {inside}")
        span = _sub(mark, _k("TimeSpan"))
        _sub(span, _k("begin"), iso_time(start, zone.begin_s))
        _sub(span, _k("end"), iso_time(start, zone.end_s))
        _sub(mark, _k("styleUrl"), f"#{_zone_style(zone.target)}")
        if zone.target is not None:
            data = _sub(mark, _k("ExtendedData"))
            for name, value in (("target", zone.target), ("uav", zone.uav), ("replan_reason", zone.replan_reason),
                                ("uav_in_zone", zone.uav_in_zone)):
                field = _sub(data, _k("Data"))
                field.set("name", name)
                _sub(field, _k("value"), "" if value is None else str(value))
        ring = _sub(_sub(_sub(mark, _k("Polygon")), _k("outerBoundaryIs")), _k("LinearRing"))
        _sub(ring, _k("coordinates"), " ".join(f"{lon!r},{lat!r}" for lon, lat in zone.ring))


def kml_text(run: RunData, geo: NetGeo) -> str:
    """The KML document of a run as text (UTF-8 XML with its declaration)."""
    ET.register_namespace("", KML_NS)
    ET.register_namespace("gx", KML_GX_NS)
    body = ET.tostring(kml_element(run, geo), encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n"


def write_kml(run: RunData, geo: NetGeo, path: Path) -> Path:
    """Write :func:`kml_text` to ``path`` atomically; returns ``path``."""
    return write_text_atomic(path, kml_text(run, geo))
