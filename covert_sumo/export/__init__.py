"""Export a ``covert-sumo run`` folder to the formats other tools open.

One module per concept: :mod:`~covert_sumo.export.georef` (network x/y -> lon/lat through
sumolib), :mod:`~covert_sumo.export.geojson`, :mod:`~covert_sumo.export.trace` (KML/GPX through
SUMO's ``traceExporter.py``), :mod:`~covert_sumo.export.replay` (the HTML page, its markup and
scripts as package data), :mod:`~covert_sumo.export.run` (one folder, all formats) and
:mod:`~covert_sumo.export.cli`. The run folder is read by :mod:`covert_sumo.results`.

From ``results/<run>/`` (``steps.csv``, ``summary.json``, ``uav_fcd.xml``; see
:mod:`covert_sumo.sim.output`) and the run's SUMO network, :func:`export_run` writes into the
same folder (or ``out_dir``):

- ``tracks.geojson`` — RFC 7946 FeatureCollection in lon/lat (WGS 84; on networks with elevation,
  built with a DEM, positions carry z [m] above sea level as their third value; the per-point
  properties always have ``target_z`` and ``uav_z``): the target's and the UAV's tracks as
  LineStrings, one Point per observation k with that row's metrics as properties (d, α, |Δα|, |Δd|,
  κ, ν, in-zone flag, phase, replan reason, ...), and the nominal zone Φ(q[k]) (annulus R1..R2,
  sector μ behind the measured target, the zone the in-zone flag is measured against) as a Polygon
  at each replan. Tracks use the lon/lat columns of ``steps.csv`` (SUMO's conversion); zone outlines
  are converted from network x/y through sumolib with the network's own
  ``<location projParameter=.. netOffset=..>``. Opens in QGIS, geojson.io, kepler.gl.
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
  zone at each slot, the curves of κ, d, ν and the UAV's height above the target below, and
  the OSM attribution. ``#t=K`` in the URL shows slot K (``#t=K&play`` also starts playing).
  For tests the page reports itself in ``<output id="status" data-ready data-errors data-slot data-target data-uav>``.

Networks without a geo projection (the synthetic test networks) get only the replay; the
geo formats are skipped, with the reason in ``ExportReport.skipped`` (:func:`export_report`).
"""

from covert_sumo.export.cli import add_export_arguments, export_command, main
from covert_sumo.export.geojson import geojson_dict, write_geojson
from covert_sumo.export.georef import NetGeo, net_geo, resolve_net
from covert_sumo.export.replay import VIEW_MARGIN_M, replay_data, replay_html
from covert_sumo.export.run import FILE_NAMES, FORMATS, ExportReport, export_report, export_run
from covert_sumo.export.source import RUN_FILES, read_run, track_altitudes
from covert_sumo.export.style import COORD_DECIMALS, TARGET_COLOUR, UAV_COLOUR, ZONE_COLOUR
from covert_sumo.export.trace import (
    GPX10_NS,
    KML_GX_NS,
    TRACE_EXPORTER_TIMEOUT_S,
    geo_fcd_text,
    trace_exporter_path,
    write_trace_exports,
)
from covert_sumo.outline import ARC_POINTS, zone_outline_xy
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import OSM_ATTRIBUTION

__all__ = [
    "ARC_POINTS", "COORD_DECIMALS", "FILE_NAMES", "FORMATS", "GPX10_NS", "KML_GX_NS", "OSM_ATTRIBUTION", "RUN_FILES",
    "TARGET_COLOUR", "TRACE_EXPORTER_TIMEOUT_S", "UAV_COLOUR", "VIEW_MARGIN_M", "ZONE_COLOUR", "ExportReport",
    "NetGeo", "RunData", "add_export_arguments", "export_command", "export_report", "export_run", "geo_fcd_text",
    "geojson_dict", "main", "net_geo", "read_run", "replay_data", "replay_html", "resolve_net", "trace_exporter_path",
    "track_altitudes", "write_geojson", "write_trace_exports", "zone_outline_xy",
]
