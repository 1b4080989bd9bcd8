"""The SUMO layer: networks from OSM, routes, the co-simulation, and the map-based predictors it registers.

Importing any module of this package registers the predictors that need a road network
(``route-aware``) in :data:`covert_sumo.prediction.PREDICTORS`.
"""

from . import predictor as _predictor  # noqa: F401  (registers route-aware)
