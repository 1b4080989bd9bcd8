"""covert_sumo: covert UAV surveillance of a ground vehicle, co-simulated with SUMO.

Implements Huang, Savkin & Ni, "Online UAV Trajectory Planning for Covert Video
Surveillance of Mobile Targets". The numerical core (``geometry``, ``kinematics``,
``zones``, ``planners``, ``metrics``, ``energy``, ``baselines``, ``mission``) imports
only numpy and scipy; ``covert_sumo.sim`` wraps SUMO and the OSM map pipeline.

Importing it turns numpy's AVX-512 paths off, so that a run flies on a processor with AVX-512 as on
one without (:mod:`covert_sumo.numpy_paths`).
"""

from .numpy_paths import pin as _pin_numpy_paths

_pin_numpy_paths()

__version__ = "0.1.0"
