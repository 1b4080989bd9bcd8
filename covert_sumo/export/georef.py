"""Geo-reference of a SUMO network through sumolib: network x/y [m] to lon/lat [deg] with the net's own projection.

Only the ``<location netOffset=.. convBoundary=.. origBoundary=.. projParameter=..>`` element of the
``.net.xml`` is read (it comes before the first edge, so even a large network is not loaded); it
goes into an empty :class:`sumolib.net.Net` with ``setLocation``, exactly as sumolib's own net
reader does, and the conversion is sumolib's ``Net.convertXY2LonLat`` (pyproj inverse projection
of x − x_offset, y − y_offset).
"""

from __future__ import annotations

import gzip
import io
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import sumolib

from covert_sumo.errors import InputFileError
from covert_sumo.results.reader import RunData

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class NetGeo:
    """The geo-reference of a SUMO network: x/y [m] -> lon/lat [deg] with its own projection."""

    proj_parameter: str  # the PROJ string of ``<location projParameter>``
    offset: tuple[float, float]  # ``netOffset`` [m]: network x/y = projected x/y + offset
    net: sumolib.net.Net = field(repr=False, compare=False)  # holds only the location

    def lonlat(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """lon, lat [deg] of network x, y [m] (scalars or sequences), by sumolib's ``convertXY2LonLat``."""
        lon, lat = self.net.convertXY2LonLat(np.array(x, dtype=float), np.array(y, dtype=float))
        return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)


def _open(path: Path) -> io.BufferedIOBase:
    """``path`` for reading, gunzipped if it is gzip."""
    with path.open("rb") as raw:
        gz = raw.read(2) == b"\x1f\x8b"
    return gzip.open(path, "rb") if gz else path.open("rb")


def net_geo(net_path: str | os.PathLike[str]) -> NetGeo | None:
    """Return the ``<location>`` projection of a ``.net.xml`` (None when the network is not geo-referenced)."""
    path = Path(net_path)
    try:
        with _open(path) as stream:
            for _, element in ET.iterparse(stream, events=("start",)):
                if element.tag == "location":
                    proj = (element.get("projParameter") or "").strip() or "!"  # "!": no projection
                    net = sumolib.net.Net()
                    net.setLocation(element.get("netOffset") or "0,0", element.get("convBoundary") or "",
                                    element.get("origBoundary") or "", proj)
                    if not net.hasGeoProj():
                        return None
                    ox, oy = net.getLocationOffset()
                    return NetGeo(proj, (ox, oy), net)
                if element.tag in ("edge", "junction"):
                    break
    except (ET.ParseError, OSError, ValueError) as exc:
        raise InputFileError(f"{path}: unreadable SUMO network ({exc}); expected a .net.xml") from exc
    return None


def resolve_net(run: RunData, net_path: str | os.PathLike[str] | None) -> Path:
    """``net_path``, else the network recorded in ``summary.json``; :class:`InputFileError` if missing."""
    if net_path is not None:
        path = Path(net_path)
    else:
        recorded = run.metrics.get("network")
        if not recorded:
            raise InputFileError(f"{run.folder / 'summary.json'}: no network recorded; pass the .net.xml (--net)")
        path = Path(recorded)
        if not path.is_absolute() and not path.is_file():
            path = run.folder / path
    if not path.is_file():
        raise InputFileError(f"{path}: SUMO network not found; pass the run's .net.xml with --net "
                             "(it is rebuilt by `covert-sumo run` into networks/.cache)")
    return path
