"""``replay.html``: one self-contained page replaying a run (see :mod:`covert_sumo.export.replay.page`).

The road network's lanes, the target and UAV moving with a time slider and a play button, the
zone at each slot, the curves of κ, d, ν and the UAV's height above the target, and the map
attribution. ``#t=K`` in the URL shows slot K (``#t=K&play`` also starts playing). For tests the
page reports itself in ``<output id="status" data-ready data-errors data-slot data-target data-uav>``.
The page's markup, style and scripts are package data files next to this module.
"""

from covert_sumo.export.replay.page import VIEW_MARGIN_M, page_template, replay_data, replay_html

__all__ = ["VIEW_MARGIN_M", "page_template", "replay_data", "replay_html"]
