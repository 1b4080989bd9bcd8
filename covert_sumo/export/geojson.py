"""GeoJSON (RFC 7946) of a run: the target's and the UAV's tracks, one point per observation, the zone at each replan.

Positions are lon/lat [deg] (WGS 84) from the ``*_lon``/``*_lat`` columns of ``steps.csv`` (SUMO's
conversion); on networks with elevation they carry z [m] above sea level as their third value.
Zone outlines Φ(q[k]) are converted from network x/y with the network's own projection
(:mod:`covert_sumo.export.georef`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, cast

from covert_sumo.atomic import write_text_atomic
from covert_sumo.export.georef import NetGeo
from covert_sumo.export.source import track_altitudes
from covert_sumo.export.style import TARGET_COLOUR, UAV_COLOUR, ZONE_COLOUR, is_finite, round_coord
from covert_sumo.outline import zone_outline_xy
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import OSM_ATTRIBUTION
from covert_sumo.results.table import StepRow

Feature = dict[str, Any]  # a GeoJSON Feature object, as json.dumps writes it


def _position(row: StepRow, role: str, with_z: bool) -> list[float]:
    """[lon, lat] [deg] of the target or the UAV in a ``steps.csv`` row, and z [m] above sea level if ``with_z``."""
    # lon, lat and z are float columns of the run-folder schema (a row's type is the union of every column's)
    position = [round_coord(cast(float, row[f"{role}_lon"])), round_coord(cast(float, row[f"{role}_lat"]))]
    return position + [round(cast(float, row[f"{role}_z"]), 3)] if with_z else position


def geojson_dict(run: RunData, geo: NetGeo) -> dict[str, Any]:
    """Return the GeoJSON FeatureCollection of a run (see the module docstring)."""
    rows = run.rows
    r1, r2, mu = run.shape
    altitudes = track_altitudes(run)
    with_z = altitudes is not None and altitudes[1]  # RFC 7946 z is above sea level: only known with elevation
    features: list[Feature] = []
    for role, colour, label in (("target", TARGET_COLOUR, "target (SUMO vehicle)"), ("uav", UAV_COLOUR, "UAV")):
        coords = [_position(r, role, with_z) for r in rows if is_finite(r.get(f"{role}_lon"), r.get(f"{role}_lat"))]
        features.append({"type": "Feature", "id": f"{role}-track",
                         "geometry": {"type": "LineString", "coordinates": coords},
                         "properties": {"kind": "track", "role": role, "name": f"{label} track",
                                        "stroke": colour, "stroke-width": 3 if role == "target" else 2,
                                        "begin_s": rows[0]["time_s"], "end_s": rows[-1]["time_s"],
                                        "points": len(coords)}})
    for r in rows:
        if not is_finite(r.get("uav_lon"), r.get("uav_lat")):
            continue
        props: dict[str, Any] = {"kind": "step", "role": "uav", "marker-color": UAV_COLOUR, "marker-size": "small"}
        props.update(r)
        features.append({"type": "Feature", "id": f"step-{r['slot']}",
                         "geometry": {"type": "Point", "coordinates": _position(r, "uav", with_z)},
                         "properties": props})
    for r in rows:
        if not r.get("replanned"):
            continue
        ring_xy = zone_outline_xy(r["target_x"], r["target_y"], r["target_heading"], r1, r2, mu)  # type: ignore[arg-type]
        lon, lat = geo.lonlat([p[0] for p in ring_xy], [p[1] for p in ring_xy])
        ring = [[round_coord(a), round_coord(b)] for a, b in zip(lon, lat, strict=True)]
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
        "name": run.folder.name,
        "metadata": {"title": run.title, "attribution": OSM_ATTRIBUTION if run.from_osm else None,
                     "crs": "WGS 84 lon/lat (RFC 7946)", "network": m.get("network"),
                     "projection": geo.proj_parameter, "net_offset": list(geo.offset), "slot_s": run.slot_s,
                     "in_zone_share": m.get("in_zone_share"), "slots": m.get("slots"),
                     "generator": "covert_sumo.export"},
        "features": features,
    }


def write_geojson(run: RunData, geo: NetGeo, path: Path) -> Path:
    """Write :func:`geojson_dict` to ``path`` atomically; returns ``path``."""
    write_text_atomic(path, json.dumps(geojson_dict(run, geo), ensure_ascii=False, allow_nan=False) + "\n")
    return path
