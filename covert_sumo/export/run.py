"""Export one run folder: which formats can be made, where they go, and why the others were skipped."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from covert_sumo.atomic import write_text_atomic
from covert_sumo.config import check_output_dir
from covert_sumo.errors import ConfigError, OutputError
from covert_sumo.export.datapackage import write_datapackage
from covert_sumo.export.fcd import write_geo_fcd
from covert_sumo.export.geojson import write_geojson
from covert_sumo.export.georef import net_geo, resolve_net
from covert_sumo.export.kml import write_kml
from covert_sumo.export.replay import replay_html
from covert_sumo.export.source import read_run
from covert_sumo.export.style import is_finite
from covert_sumo.export.trace import trace_exporter_path, write_gpx
from covert_sumo.results.schema import EXPORT_FILES
from covert_sumo.sim.output import add_summary_files

FORMATS = ("datapackage", "fcd", "geojson", "kml", "gpx", "html")
FILE_NAMES = EXPORT_FILES  # format -> file name in the run folder (geojson: the first of its layer files)
GEO_FORMATS = ("fcd", "geojson", "kml", "gpx")  # need lon/lat: a geo-referenced network


@dataclass
class ExportReport:
    """Files written and formats skipped (with the reason) by :func:`export_report`."""

    written: list[Path] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)


def export_report(run_dir: str | os.PathLike[str], net_path: str | os.PathLike[str] | None = None, *,
                  formats: Sequence[str] = FORMATS,
                  out_dir: str | os.PathLike[str] | None = None) -> ExportReport:
    """Export a run folder; returns the files written and the formats skipped with the reason.

    Parameters
    ----------
    run_dir : path-like
        Folder written by ``covert-sumo run``.
    net_path : path-like, optional
        The run's ``.net.xml`` (default: the network recorded in ``summary.json``).
    formats : sequence of {"datapackage", "fcd", "geojson", "kml", "gpx", "html"}
        What to write (default all).
    out_dir : path-like, optional
        Output folder (default ``run_dir``).

    Returns
    -------
    ExportReport
        The files written, in the order of :data:`FORMATS`, and the formats skipped. Written into
        the run folder, they are added to its ``summary.json`` ``files`` (atomically).
    """
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise ConfigError(f"formats={list(formats)!r}: accepted are {', '.join(FORMATS)}")
    run = read_run(run_dir)
    net = resolve_net(run, net_path)
    out = Path(out_dir) if out_dir is not None else run.folder
    check_output_dir(out, "out_dir" if out_dir is not None else "run folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output folder ({exc.strerror or exc}); expected a folder "
                          "path you can write to") from None
    report = ExportReport()
    geo_formats = [f for f in formats if f in GEO_FORMATS]
    geo = net_geo(net) if geo_formats else None
    has_lonlat = any(is_finite(r.get("uav_lon"), r.get("uav_lat")) for r in run.rows)
    if geo_formats and (geo is None or not has_lonlat):
        for f in geo_formats:
            report.skipped[f] = (f"{net.name} has no geo projection (projParameter '!'), so there is no lon/lat; "
                                 "geo formats need an OSM-based network")
        geo_formats = []
    if "datapackage" in formats:
        report.written.append(write_datapackage(run, out / FILE_NAMES["datapackage"]))
    if "fcd" in geo_formats:
        report.written.append(write_geo_fcd(run, out / FILE_NAMES["fcd"], geo))
    if "geojson" in geo_formats and geo is not None:
        report.written += write_geojson(run, geo, out)
    if "kml" in geo_formats and geo is not None:
        report.written.append(write_kml(run, geo, out / FILE_NAMES["kml"]))
    if "gpx" in geo_formats:
        if trace_exporter_path() is None:
            report.skipped["gpx"] = "SUMO tools/traceExporter.py not found"
        else:
            report.written.append(write_gpx(run, out / FILE_NAMES["gpx"], geo))
    if "html" in formats:
        path = out / FILE_NAMES["html"]
        write_text_atomic(path, replay_html(run, net))
        report.written.append(path)
    if out.resolve() == run.folder.resolve():  # the run folder's summary.json lists its files, the exports too
        add_summary_files(run.folder, [path.name for path in report.written])
    return report


def export_run(run_dir: str | os.PathLike[str], net_path: str | os.PathLike[str] | None = None, *,
               formats: Sequence[str] = FORMATS,
               out_dir: str | os.PathLike[str] | None = None) -> list[Path]:
    """Export a run folder to GeoJSON, KML, GPX and the HTML replay; returns the files written.

    Formats that cannot be made (no geo projection, no SUMO tools) are left out; use
    :func:`export_report` to learn why.
    """
    return export_report(run_dir, net_path, formats=formats, out_dir=out_dir).written
