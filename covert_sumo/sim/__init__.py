"""The SUMO layer: networks from OSM, routes, the co-simulation, and the map-based predictors it registers.

Importing any module of this package registers the predictors that need a road network
(``route-aware``, ``road-network``) in :data:`covert_sumo.prediction.PREDICTORS`.
"""

from . import predictor as _predictor  # noqa: F401  (registers route-aware)
from . import road_network as _road_network  # noqa: F401  (registers road-network)
