"""GeoJSON (RFC 7946) of a run, one file per geometry kind: the tracks, a point per observation, the zones.

GIS tools read one geometry type per layer (GDAL reports a mixed file as ``Geometry: Unknown``
and cannot convert it to a Shapefile), so a run gives three FeatureCollections:

- ``tracks.geojson`` — LineStrings: the target's and the UAV's track, with ``begin``/``end``
  (ISO 8601 UTC, :mod:`covert_sumo.export.clock`) and ``begin_s``/``end_s`` [s of SUMO time];
  a team's run has one per target j and UAV i (:func:`covert_sumo.export.source.vehicles`), each
  also with its ``vehicle`` id (``target``, ``uav``, ``target1``, ``uav1``, ...) and ``index`` (j or i)
  and its own ``stroke`` colour (:func:`~covert_sumo.export.style.uav_colour`, ``target_colour``);
- ``steps.geojson`` — Points: every vehicle at each observation k, each with its ``role``, ``time``
  (ISO 8601, for a GIS time slider) and that ``steps.csv`` row's typed columns (numbers, booleans,
  strings, null where empty: d, α, |Δα|, |Δd|, κ, ν, in-zone flag, phase, replan reason, ...;
  units in :mod:`covert_sumo.results.schema`), every feature with the same properties; the wall
  clock columns (``planner_ms``) are left out, so the same inputs give the same bytes. In a team's
  run a point also has ``vehicle``, ``index`` and the columns of its ``team.csv``/``targets.csv`` row
  (``team.csv``'s ``role`` as ``team_role``); the members' ``steps.csv`` columns are null but for
  those their own table has (``uav_x``, ``disguise``, ``phase``, ...) and their lon/lat;
- ``zones.geojson`` — Polygons: the nominal zone Φ(q[k]) at each replan
  (:mod:`covert_sumo.export.zone_rings`) with ``begin``/``end`` (until the next replan), whether
  the UAV was in it (``uav_in_zone``) and the replan reason; a team's run has every target j's
  zones (at the replans of the UAV assigned to it, until j's next or until no UAV is assigned to j),
  each with its ``target`` j and
  ``uav``, id ``target1-zone-5``, ... and filled in the target's colour.

Positions are lon/lat [deg] (WGS 84) from the ``*_lon``/``*_lat`` columns of ``steps.csv``
(SUMO's conversion; a team's other members: their x/y through the network's projection); on
networks with elevation the tracks and points carry z [m] above sea level as their third value
(a team's other members: ``team.csv``'s ``uav_z``, ``targets.csv``'s ``target_z``). Styling follows the simplestyle
convention (``stroke``, ``fill``, ``marker-color``) with the colours of :mod:`covert_sumo.export.style`.
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
from typing import Any, cast

from covert_sumo.atomic import write_text_atomic
from covert_sumo.export.clock import iso_time, start_time
from covert_sumo.export.georef import NetGeo
from covert_sumo.export.source import track_altitudes, vehicles
from covert_sumo.export.style import ZONE_COLOUR, is_finite, round_coord, target_colour
from covert_sumo.export.zone_rings import ZoneRing, zone_rings
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import GEOJSON_LAYER_FILES, NONDETERMINISTIC_COLUMNS, OSM_ATTRIBUTION, vehicle_id
from covert_sumo.results.table import StepRow

Feature = dict[str, Any]  # a GeoJSON Feature object, as json.dumps writes it


def _position(row: StepRow, role: str, with_z: bool) -> list[float]:
    """[lon, lat] [deg] of the target or the UAV in a ``steps.csv`` row, and z [m] above sea level if ``with_z``."""
    # lon, lat and z are float columns of the run-folder schema (a row's type is the union of every column's)
    position = [round_coord(cast(float, row[f"{role}_lon"])), round_coord(cast(float, row[f"{role}_lat"]))]
    z = row.get(f"{role}_z")
    return position + [round(cast(float, z), 3)] if with_z and is_finite(z) else position


def _collection(run: RunData, geo: NetGeo, layer: str, features: list[Feature]) -> dict[str, Any]:
    m = run.metrics
    return {
        "type": "FeatureCollection",
        "name": f"{run.folder.name} {layer}",
        "metadata": {"title": run.title, "layer": layer, "attribution": OSM_ATTRIBUTION if run.from_osm else None,
                     "crs": "WGS 84 lon/lat (RFC 7946)", "network": m.get("network"),
                     "projection": geo.proj_parameter, "net_offset": list(geo.offset), "slot_s": run.slot_s,
                     "start_time": iso_time(start_time(run), 0.0), "in_zone_share": m.get("in_zone_share"),
                     "slots": m.get("slots"), "generator": "covert_sumo.export"},
        "features": features,
    }


def _zone(zone: ZoneRing, shape: tuple[float, float, float], start: dt.datetime) -> Feature:
    """The Polygon of one zone; a team's names its ``target`` and the ``uav`` assigned, in the target's colour."""
    r1, r2, mu = shape
    team = zone.target is not None
    colour = target_colour(cast(int, zone.target)) if team else ZONE_COLOUR
    which = {"target": zone.target, "uav": zone.uav} if team else {}
    prefix = f"{vehicle_id('target', cast(int, zone.target))}-" if team else ""
    return {"type": "Feature", "id": f"{prefix}zone-{zone.slot}",
            "geometry": {"type": "Polygon", "coordinates": [[list(p) for p in zone.ring]]},
            "properties": {"kind": "zone", "slot": zone.slot, **which, "begin": iso_time(start, zone.begin_s),
                           "end": iso_time(start, zone.end_s), "begin_s": zone.begin_s, "end_s": zone.end_s,
                           "replan_reason": zone.replan_reason, "uav_in_zone": zone.uav_in_zone,
                           "r1_m": r1, "r2_m": r2, "mu_rad": mu,
                           "fill": colour, "fill-opacity": 0.15, "stroke": colour}}


def geojson_layers(run: RunData, geo: NetGeo) -> dict[str, dict[str, Any]]:
    """The three FeatureCollections of a run by layer name (``tracks``, ``steps``, ``zones``; module docstring)."""
    rows = run.rows
    start = start_time(run)
    altitudes = track_altitudes(run)
    with_z = altitudes is not None and altitudes[1]  # RFC 7946 z is above sea level: only known with elevation
    begin_s, end_s = cast(float, rows[0]["time_s"]), cast(float, rows[-1]["time_s"])
    fleet = vehicles(run, geo)
    team = fleet[0].team
    names = [n for n in dict.fromkeys(n for v in fleet for r in v.rows for n in r) if n not in NONDETERMINISTIC_COLUMNS]
    tracks: list[Feature] = []
    steps: list[Feature] = []
    for vehicle in fleet:
        role = vehicle.role
        located = vehicle.located()
        which = {"vehicle": vehicle.id, "index": vehicle.index} if team else {}
        tracks.append({"type": "Feature", "id": f"{vehicle.id}-track",
                       "geometry": {"type": "LineString", "coordinates": [_position(r, role, with_z) for r in located]},
                       "properties": {"kind": "track", "role": role, **which, "name": f"{vehicle.name} track",
                                      "begin": iso_time(start, begin_s), "end": iso_time(start, end_s),
                                      "begin_s": begin_s, "end_s": end_s,
                                      "points": len(located), "stroke": vehicle.colour,
                                      "stroke-width": 3 if role == "target" else 2}})
        for r in located:
            props: dict[str, Any] = {"kind": "step", "role": role, "time": iso_time(start, cast(float, r["time_s"]))}
            props.update((name, r.get(name)) for name in names)
            props.update({"marker-color": vehicle.colour, "marker-size": "small"})
            steps.append({"type": "Feature", "id": f"{vehicle.id}-{r['slot']}",
                          "geometry": {"type": "Point", "coordinates": _position(r, role, with_z)},
                          "properties": props})
    zones = [_zone(z, run.shape, start) for z in zone_rings(run, geo)]
    return {"tracks": _collection(run, geo, "tracks", tracks), "steps": _collection(run, geo, "steps", steps),
            "zones": _collection(run, geo, "zones", zones)}


def write_geojson(run: RunData, geo: NetGeo, out_dir: Path) -> list[Path]:
    """Write the three layers of :func:`geojson_layers` into ``out_dir`` atomically; returns the files."""
    return [write_text_atomic(out_dir / GEOJSON_LAYER_FILES[layer],
                              json.dumps(data, ensure_ascii=False, allow_nan=False) + "\n")
            for layer, data in geojson_layers(run, geo).items()]
