"""``replay.html``: one self-contained page replaying a run (see :mod:`covert_sumo.export.replay.page`).

The road network's lanes, every vehicle (the target and the UAV; a team's every target and UAV)
moving in its own colour, named in a legend, with a time slider and a play button, the zone at
each slot (a team's: every target's, in its colour, and whether and by which UAV it is covered),
the curves of κ, d, ν and the UAV's height above the target, and the map attribution.
``#t=K`` in the URL shows slot K (``#t=K&play`` also starts playing). For tests the page reports
itself in ``<output id="status" data-ready data-errors data-slot data-target data-uav data-vehicles>``
(``data-vehicles``: ``id:x,y`` [m] of each vehicle at the slot shown), a team's also in
``data-coverage`` (``target-id:uav-id`` per target at the slot shown, ``none`` if no UAV covers it,
``unknown`` if not recorded).
The page's markup, style and scripts are package data files next to this module.
"""

from covert_sumo.export.replay.page import VIEW_MARGIN_M, page_template, replay_data, replay_html

__all__ = ["VIEW_MARGIN_M", "page_template", "replay_data", "replay_html"]
