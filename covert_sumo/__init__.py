"""covert_sumo: covert UAV surveillance of a ground vehicle, co-simulated with SUMO.

Implements Huang, Savkin & Ni, "Online UAV Trajectory Planning for Covert Video
Surveillance of Mobile Targets". The numerical core (``geometry``, ``kinematics``,
``zones``, ``planners``, ``metrics``, ``energy``, ``baselines``, ``mission``) imports
only numpy and scipy; ``covert_sumo.sim`` wraps SUMO and the OSM map pipeline.
"""

__version__ = "0.1.0"
