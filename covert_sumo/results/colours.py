"""The colours of every output: the target red, the UAV blue, its zone green (matplotlib's ``tab:`` colours).

Used by ``tracks.png`` (:mod:`covert_sumo.results.figure`), the study figures
(:mod:`covert_sumo.studies.plots`) and the export formats (:mod:`covert_sumo.export.style`);
sumo-gui (:mod:`covert_sumo.sim.session`) draws the same colours, so a vehicle has one colour
everywhere.

A team gives each UAV i and each target j a colour of its own: :func:`uav_colour` and
:func:`target_colour` take them from two disjoint palettes of matplotlib's ``tab10``/``tab20`` hex
values, without the zone's green and the out-of-zone orange, so UAV 0 keeps ``tab:blue`` and
target 0 ``tab:red``; past eight the palette starts again.
"""

TARGET_COLOUR = "#d62728"  # tab:red
UAV_COLOUR = "#1f77b4"  # tab:blue
ZONE_COLOUR = "#2ca02c"  # tab:green
OUT_OF_ZONE_COLOUR = "#ff7f0e"  # tab:orange: the UAV's slots out of its zone in the figures

# tab:blue, tab:purple, tab:cyan, tab:olive, then their tab20 light variants
UAV_PALETTE = (UAV_COLOUR, "#9467bd", "#17becf", "#bcbd22", "#aec7e8", "#c5b0d5", "#9edae5", "#dbdb8d")
# tab:red, tab:brown, tab:pink, tab:gray, then their tab20 light variants
TARGET_PALETTE = (TARGET_COLOUR, "#8c564b", "#e377c2", "#7f7f7f", "#ff9896", "#c49c94", "#f7b6d2", "#c7c7c7")


def uav_colour(i: int) -> str:
    """``#rrggbb`` of UAV ``i`` (UAV 0: :data:`UAV_COLOUR`)."""
    return UAV_PALETTE[i % len(UAV_PALETTE)]


def target_colour(j: int) -> str:
    """``#rrggbb`` of target ``j`` (target 0: :data:`TARGET_COLOUR`)."""
    return TARGET_PALETTE[j % len(TARGET_PALETTE)]
