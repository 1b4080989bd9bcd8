"""Export a ``covert-sumo run`` folder to the formats other tools open.

One module per concept: :mod:`~covert_sumo.export.georef` (network x/y -> lon/lat through
sumolib), :mod:`~covert_sumo.export.clock` (SUMO time -> ISO 8601 from the mission start time),
:mod:`~covert_sumo.export.style` (the colours of every output), :mod:`~covert_sumo.export.fcd`
(the geo FCD), :mod:`~covert_sumo.export.datapackage`, :mod:`~covert_sumo.export.geojson`,
:mod:`~covert_sumo.export.kml`, :mod:`~covert_sumo.export.trace` (GPX through SUMO's ``traceExporter.py``),
:mod:`~covert_sumo.export.zone_rings` (the zone at each replan in lon/lat),
:mod:`~covert_sumo.export.replay` (the HTML page, its markup and scripts as package data),
:mod:`~covert_sumo.export.run` (one folder, all formats) and :mod:`~covert_sumo.export.cli`.
The run folder is read by :mod:`covert_sumo.results`; :mod:`~covert_sumo.export.source` gives every
format the run's vehicles (:func:`~covert_sumo.export.source.vehicles`).

From ``results/<run>/`` (``steps.csv``, ``summary.json``, ``uav_fcd.xml``; see
:mod:`covert_sumo.sim.output`) and the run's SUMO network, :func:`export_run` writes into the
same folder (or ``out_dir``), by format, each showing the target and the UAV of ``steps.csv``
or, for a team's run (``team.csv``, ``targets.csv``), every UAV i and every target j in a colour of
its own (:func:`~covert_sumo.export.style.uav_colour`, ``target_colour``; UAV 0 and target 0 keep the
single run's colours):

- ``datapackage`` — ``datapackage.json``: the table schema of ``steps.csv`` (each column's type, unit
  and description, from :data:`covert_sumo.results.schema.COLUMNS`) as a Frictionless Tabular Data
  Package; written for every run, geo-referenced or not.
- ``fcd`` — ``uav_fcd_geo.xml``: ``uav_fcd.xml`` (valid against SUMO's ``fcd_file.xsd``, every
  target and UAV) with x = lon, y = lat [deg], SUMO's ``--fcd-output.geo`` convention, which SUMO's
  ``traceExporter.py`` converts to GPX/KML with the right lon/lat; a team's other UAVs and targets
  are vehicles of their own (``uav1``, ``target1``, ...).
- ``geojson`` — three RFC 7946 files, one geometry kind each, for QGIS, geojson.io, kepler.gl:
  ``tracks.geojson`` (a LineString per vehicle), ``steps.geojson`` (a Point per vehicle and observation
  with the typed ``steps.csv`` row and an ISO 8601 ``time``), ``zones.geojson`` (the nominal zone Φ(q[k]) at
  each replan, with ``begin``/``end``).
- ``kml`` — ``tracks.kml``, valid OGC KML 2.2 (with ``gx``): folders ``Tracks`` (a time-stamped
  ``gx:Track`` per vehicle, so Google Earth's time slider animates them) and ``Zones`` (a Polygon
  with a ``TimeSpan`` per replan); the same colours as every other output.
- ``gpx`` — ``tracks.gpx``, written by SUMO's own ``tools/traceExporter.py`` from the geo FCD, with
  ISO 8601 times and, on networks with elevation, ``<ele>``; a track per vehicle.
- ``html`` — ``replay.html``: one self-contained page (no network access, data embedded as JSON): the
  road network's lanes, every vehicle moving in its colour (with a legend) with a time slider and a
  play button, the zone at each slot, the curves of κ, d, ν and the UAV's height above the target
  below, and the OSM attribution. ``#t=K`` in the URL shows slot K (``#t=K&play`` also starts
  playing). For tests the page reports itself in ``<output id="status" data-ready data-errors
  data-slot data-target data-uav data-vehicles>`` (``data-vehicles``: ``id:x,y`` of each vehicle [m]).

Times are the mission start time (``[sim] start_time``, a fixed default) plus SUMO time, so the same
inputs give the same bytes on any day; altitudes z [m] are above the ground on networks without
elevation and above sea level on networks built with a DEM.

Networks without a geo projection (the synthetic test networks) get only the replay; the
geo formats are skipped, with the reason in ``ExportReport.skipped`` (:func:`export_report`).
"""

from covert_sumo.export.cli import add_export_arguments, export_command, main
from covert_sumo.export.clock import iso_time, start_time
from covert_sumo.export.datapackage import datapackage_dict, write_datapackage
from covert_sumo.export.fcd import geo_fcd_text, write_geo_fcd
from covert_sumo.export.geojson import geojson_layers, write_geojson
from covert_sumo.export.georef import NetGeo, net_geo, resolve_net
from covert_sumo.export.kml import KML_GX_NS, KML_NS, kml_text, write_kml
from covert_sumo.export.replay import VIEW_MARGIN_M, replay_data, replay_html
from covert_sumo.export.run import FILE_NAMES, FORMATS, ExportReport, export_report, export_run
from covert_sumo.export.source import RUN_FILES, Vehicle, read_run, track_altitudes, vehicles
from covert_sumo.export.style import (
    COORD_DECIMALS,
    TARGET_COLOUR,
    UAV_COLOUR,
    ZONE_COLOUR,
    kml_colour,
    target_colour,
    uav_colour,
)
from covert_sumo.export.trace import GPX10_NS, TRACE_EXPORTER_TIMEOUT_S, trace_exporter_path, write_gpx
from covert_sumo.export.zone_rings import ZoneRing, zone_rings
from covert_sumo.outline import ARC_POINTS, zone_outline_xy
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import DATAPACKAGE_FILE, GEO_FCD_FILE, OSM_ATTRIBUTION
from covert_sumo.results.schema import GEOJSON_LAYER_FILES as LAYER_FILES

__all__ = [
    "ARC_POINTS", "COORD_DECIMALS", "DATAPACKAGE_FILE", "ExportReport", "FILE_NAMES", "FORMATS", "GEO_FCD_FILE",
    "GPX10_NS", "KML_GX_NS", "KML_NS", "LAYER_FILES", "NetGeo", "OSM_ATTRIBUTION", "RUN_FILES", "RunData",
    "TARGET_COLOUR", "TRACE_EXPORTER_TIMEOUT_S", "UAV_COLOUR", "VIEW_MARGIN_M", "Vehicle", "ZONE_COLOUR", "ZoneRing",
    "add_export_arguments", "datapackage_dict", "export_command", "export_report", "export_run", "geo_fcd_text",
    "geojson_layers", "iso_time", "kml_colour", "kml_text", "main", "net_geo", "read_run", "replay_data",
    "replay_html", "resolve_net", "start_time", "target_colour", "trace_exporter_path", "track_altitudes",
    "uav_colour", "vehicles", "write_datapackage", "write_geo_fcd", "write_geojson", "write_gpx", "write_kml",
    "zone_outline_xy", "zone_rings",
]
