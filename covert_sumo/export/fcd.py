"""The geo FCD of a run: ``uav_fcd.xml`` with x = lon, y = lat [deg], as ``sumo --fcd-output.geo`` writes it.

``uav_fcd.xml`` (:mod:`covert_sumo.sim.output`) has network x/y [m] and validates against SUMO's
``fcd_file.xsd``, which has no lon/lat attributes. SUMO's convention for geo coordinates in FCD
is a second file whose x and y are the longitude and latitude (``--fcd-output.geo``); that is
what SUMO's ``tools/traceExporter.py`` reads for its GPX/KML output. The lon/lat come from
``steps.csv`` (SUMO's own conversion, ``simulation.convertGeo``), one timestep per row.

A team's ``uav_fcd.xml`` has every UAV and target (ids ``uav1``, ``target1``, ...;
:func:`covert_sumo.export.source.vehicles`); each gets the lon/lat of its own vehicle, its
other attributes kept. Members the file lacks (a folder written before ``uav_fcd.xml`` had them)
are added from ``team.csv``/``targets.csv`` with their lon/lat, SUMO ``angle`` [deg clockwise
from north], the ``type`` of UAV 0 or target 0, and where known ``z`` [m] and ``speed`` [m/s].
Without the network's projection (``geo``), or without the team's tables, the members have no
lon/lat and are left out.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import cast
from xml.sax.saxutils import quoteattr

from covert_sumo.atomic import write_text_atomic
from covert_sumo.errors import InputFileError
from covert_sumo.export.georef import NetGeo
from covert_sumo.export.source import vehicles
from covert_sumo.export.style import COORD_DECIMALS, is_finite
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import FCD_XML
from covert_sumo.results.table import StepRow

XSD_LOCATION = "http://sumo.dlr.de/xsd/fcd_file.xsd"


def _member(vehicle_id: str, role: str, row: StepRow, vehicle_type: str | None) -> str:
    """The ``<vehicle>`` of a team's other UAV or target at one timestep (x = lon, y = lat)."""
    lon, lat, heading = (cast(float, row[f"{role}_{n}"]) for n in ("lon", "lat", "heading"))
    attrs = {"id": vehicle_id, "x": f"{lon:.{COORD_DECIMALS}f}", "y": f"{lat:.{COORD_DECIMALS}f}"}
    z, speed = row.get(f"{role}_z"), row.get(f"{role}_speed")
    if is_finite(z):
        attrs["z"] = f"{z:.4f}"
    attrs["angle"] = f"{(90.0 - math.degrees(heading)) % 360.0:.4f}"  # SUMO: clockwise from north
    if vehicle_type is not None:
        attrs["type"] = vehicle_type
    if is_finite(speed):
        attrs["speed"] = f"{speed:.4f}"
    return "        <vehicle " + " ".join(f"{a}={quoteattr(v)}" for a, v in attrs.items()) + "/>"


def geo_fcd_text(run: RunData, geo: NetGeo | None = None) -> str:
    """The geo FCD of a run (see the module docstring); :class:`InputFileError` if it does not match ``steps.csv``.

    ``geo`` (the network's projection) gives a team's other members their lon/lat; without it they are left out.
    """
    fcd_path = run.folder / FCD_XML
    rows = run.rows
    fleet = {v.id: v for v in vehicles(run, geo)}
    located = {vid: {r["slot"]: r for r in v.located()} for vid, v in fleet.items()}
    types: dict[str, str] = {}  # role -> the FCD type of its vehicle of index 0
    present: set[str] = set()  # the vehicles of the current timestep in uav_fcd.xml
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<fcd-export xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
           f'xsi:noNamespaceSchemaLocation="{XSD_LOCATION}">']
    k = -1
    try:
        for event, element in ET.iterparse(str(fcd_path), events=("start", "end")):
            if event == "start" and element.tag == "timestep":
                k += 1
                if k >= len(rows):
                    raise InputFileError(f"{fcd_path}: more timesteps than the {len(rows)} rows of steps.csv")
                out.append(f'    <timestep time={quoteattr(element.get("time", "0"))}>')
                present.clear()
            elif event == "end" and element.tag == "timestep":
                slot = rows[k]["slot"]
                out += [_member(vid, v.role, located[vid][slot], types.get(v.role)) for vid, v in fleet.items()
                        if v.index > 0 and vid not in present and slot in located[vid]]
                out.append("    </timestep>")
                element.clear()
            elif event == "end" and element.tag == "vehicle":
                attrs = dict(element.attrib)
                vid = attrs.get("id", "")
                present.add(vid)
                vehicle, row = fleet.get(vid), located.get(vid, {}).get(rows[k]["slot"])
                if vehicle is None or (vehicle.index > 0 and row is None):
                    continue  # a member without lon/lat (no geo, or no team.csv/targets.csv to know it by): left out
                if row is None:
                    raise InputFileError(f"{fcd_path}: vehicle {vid!r} at timestep {k} has no lon/lat in "
                                         "steps.csv; expected a run on a geo-referenced network")
                if vehicle.index == 0 and "type" in attrs:
                    types[vehicle.role] = attrs["type"]
                for legacy in ("lon", "lat"):  # run folders of earlier versions have them; SUMO's schema has not
                    attrs.pop(legacy, None)
                lon, lat = (cast(float, row[f"{vehicle.role}_{n}"]) for n in ("lon", "lat"))
                attrs["x"], attrs["y"] = f"{lon:.{COORD_DECIMALS}f}", f"{lat:.{COORD_DECIMALS}f}"
                out.append("        <vehicle " + " ".join(f"{a}={quoteattr(v)}" for a, v in attrs.items()) + "/>")
    except ET.ParseError as exc:
        raise InputFileError(f"{fcd_path}: not valid FCD XML ({exc})") from exc
    if k + 1 != len(rows):
        raise InputFileError(f"{fcd_path}: {k + 1} timesteps for the {len(rows)} rows of steps.csv; expected one "
                             "timestep per observation")
    out.append("</fcd-export>")
    return "\n".join(out) + "\n"


def write_geo_fcd(run: RunData, path: Path, geo: NetGeo | None = None) -> Path:
    """Write :func:`geo_fcd_text` to ``path`` atomically; returns ``path``."""
    return write_text_atomic(path, geo_fcd_text(run, geo))
