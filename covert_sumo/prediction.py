"""Target prediction: the observation, the predictor seam and its registry, the map-free predictors (paper §II-B, (3)).

A predictor turns the latest observation of the target into poses for the next
slots, each with an uncertainty disc radius that grows by a bounded amount per slot.
Predictors are plug-ins: :data:`PREDICTORS` maps a name to the predictor's parameter
class (a :class:`~covert_sumo.params.Section`) and a factory ``(params, context) ->
Predictor``. The oracle (the paper's perfect-prediction assumption) and a
constant-velocity extrapolation are registered here; the route-aware predictor needs the
road map and is registered by ``covert_sumo.sim.predictor``.

What a tracker observes of a target on a road (lane, lane position, the lights ahead, its
own speed history, ...) is a typed :class:`RoadObservation`, filled by the SUMO layer and
read by the map-based predictors; the map-free ones use only the pose and speed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from .config import UavLimits
from .errors import ConfigError
from .params import Section, param
from .registry import Registry
from .zones import ZoneShape, check_uncertainty

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SignalAhead:
    """A traffic light ahead of the target: what the camera sees and the map gives."""

    distance_m: float  # to its stop line along the road [m]
    state: str  # SUMO link state now (r, y, G, ...)
    switches: tuple[tuple[float, str], ...] | None = None  # (seconds from now, state); with signal timing only


@dataclass(frozen=True)
class RoadObservation:
    """The target on the road network at one observation (map matching plus what a tracker records)."""

    edge_id: str
    lane_id: str
    lane_pos_m: float  # position of the front along the lane [m]
    route_index: int | None = None  # index of the edge in the target's route, where the route is known
    z_m: float = 0.0  # height of the front above the network's datum [m]
    pitch_rad: float = 0.0  # road slope under the car [rad]
    signals_ahead: tuple[SignalAhead, ...] = ()  # nearest first
    speed_history_mps: tuple[float, ...] = ()  # measured speeds of the last slots, current last [m/s]
    lane_history: tuple[str, ...] = ()  # the lanes of those slots
    vehicle_class: str = "passenger"
    vehicle_length_m: float | None = None
    max_accel_mps2: float | None = None  # the vehicle class's acceleration [m/s^2]
    max_decel_mps2: float | None = None  # the vehicle class's comfortable deceleration [m/s^2]
    accel_mps2: float | None = None  # measured acceleration now [m/s^2]
    allowed_speed_mps: float | None = None  # the lane limit times the driver's speed factor [m/s]
    vehicle_signals: int | None = None  # SUMO getSignals() bits (1 right blinker, 2 left blinker), where observed
    # the signal heads of the car's lane, as a camera sees them: (the lane the connection leads into, its internal
    # lane if it has one, and the link's SUMO state now) for every signalised connection leaving the current lane
    lane_signals: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class TargetObservation:
    """Measured target state at the start of a slot."""

    slot: int
    x: float  # [m]
    y: float  # [m]
    heading: float  # phi [rad]
    speed: float  # [m/s]
    road: RoadObservation | None = None  # on a road network (None on synthetic roads)


@dataclass(frozen=True)
class PredictedBranch:
    """One route the target may take (or, ``timing``, its route at another timing), in a mixture: weight and poses."""

    name: str  # the road it takes next (what ``BranchingPredictor.branch_set`` reports); a timing branch's own name
    weight: float  # probability; the branches of a prediction sum to 1
    poses: FloatArray  # (H, 3) x [m], y [m], heading [rad] for slots k+1..k+H
    uncertainty_m: FloatArray  # (H,) disc radius e [m]
    heading_uncertainty_rad: FloatArray  # (H,)
    roads: tuple[str, ...] = ()  # the roads it drives from the target's road on, in order (SUMO edge IDs), if known
    timing: bool = False  # a route branch's route at another timing (a start hedge), not another route


@dataclass(frozen=True)
class Prediction:
    """Predicted poses (x [m], y [m], heading [rad]) for slots k+1..k+H and their uncertainty.

    A prediction over several routes (or timings, :attr:`PredictedBranch.timing`) also lists its ``branches``,
    heaviest first; ``poses`` and the uncertainties are then those of the heaviest. Without branches the
    prediction is one route.
    """

    poses: FloatArray  # (H, 3)
    uncertainty_m: FloatArray  # (H,) disc radius e
    heading_uncertainty_rad: FloatArray  # (H,)
    branches: tuple[PredictedBranch, ...] = ()

    @classmethod
    def mixture(cls, branches: Sequence[PredictedBranch]) -> Prediction:
        """The prediction of weighted ``branches`` (at least one), heaviest first."""
        ordered = tuple(sorted(branches, key=lambda b: -b.weight))
        top = ordered[0]
        return cls(top.poses, top.uncertainty_m, top.heading_uncertainty_rad, ordered)

    @property
    def route_branches(self) -> tuple[PredictedBranch, ...]:
        """The branches that are routes (not ``timing`` ones), heaviest first."""
        return tuple(b for b in self.branches if not b.timing)

    @property
    def branch_count(self) -> int:
        """How many routes the prediction keeps (1 without branches; timing branches are not routes)."""
        return max(len(self.route_branches), 1)

    def nearest(self, k: int, x: float, y: float) -> tuple[float, float]:
        """(distance [m], uncertainty radius e [m]) of the branch whose slot-k pose is nearest to (x, y).

        ``k`` indexes the predicted slots (0 is slot k+1 of the prediction). The target has left the
        predicted region when the distance exceeds that branch's e: it is outside every branch's disc.
        """
        routes = self.branches or (PredictedBranch("", 1.0, self.poses, self.uncertainty_m,
                                                   self.heading_uncertainty_rad),)
        best = min(routes, key=lambda b: math.hypot(x - b.poses[k, 0], y - b.poses[k, 1]) - b.uncertainty_m[k])
        return math.hypot(x - best.poses[k, 0], y - best.poses[k, 1]), float(best.uncertainty_m[k])


def true_branch_weight(prediction: Prediction, driven: Sequence[str]) -> float | None:
    """Weight the prediction gave to what the target then did: the branches whose roads it drove (evaluation only).

    ``driven``: the roads (edge IDs) the target was on at the prediction's slot and the slots after
    it, in order. A branch agrees when ``driven`` follows its roads in order, or leaves them only
    after the last. None when the prediction has no branch with roads (one route, or map-free).
    """
    named = [b for b in prediction.branches if b.roads]
    if not named:
        return None
    return float(sum(b.weight for b in named if drove_along(b.roads, driven)))


def drove_along(roads: Sequence[str], driven: Sequence[str]) -> bool:
    """True if ``driven`` follows ``roads`` in order (repeats allowed), or leaves them only after the last."""
    at = 0
    for road in driven:
        if road == roads[at]:
            continue
        try:
            at = roads.index(road, at)
        except ValueError:
            return at == len(roads) - 1
    return True


class Predictor(Protocol):
    """Anything with a ``name`` and ``predict(observation, horizon) -> Prediction``."""

    name: str

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        """Poses and uncertainty for the next ``horizon`` slots."""
        ...


@runtime_checkable
class BranchingPredictor(Protocol):
    """A predictor over several possible routes: it also tells which branches it keeps now."""

    def branch_set(self, observation: TargetObservation, horizon: int) -> tuple[str, ...]:
        """The kept branches for this observation, heaviest first, each named by the road it takes next.

        Called every slot: the online loop replans (``branch-change``) when this changes, i.e. when a
        branch is pruned, a new one comes into reach at the next junction, or a blinker reorders them.
        """
        ...


@runtime_checkable
class RoadAheadPredictor(Protocol):
    """A predictor that knows the road the target will drive, whatever its speed.

    The route-aware one drives the target's route; the road-network one its most probable branch, or
    the branch of the roads given.
    """

    def road_ahead(self, observation: TargetObservation, distances_m: FloatArray,
                   roads: Sequence[str] | None = None) -> FloatArray | None:
        """Poses (n, 3) [m, m, rad] the target will have at ``distances_m`` [m] driven from now (None: unknown).

        ``roads``: a :attr:`PredictedBranch.roads` of the predictor's last mixture, to look along that branch
        (None: the most probable; a predictor of one route does not read it).
        """
        ...


@dataclass(frozen=True)
class PredictionContext:
    """What a predictor factory may use besides its parameters: the UAV's limits, the zone, the truth if known."""

    limits: UavLimits
    shape: ZoneShape
    track: FloatArray | None = None  # (K+1, 3) true target track (for the oracle), where known


PredictorFactory = Callable[[Section, PredictionContext], Predictor]
PREDICTORS: Registry[PredictorFactory] = Registry("predictor")
TRUE_TRACK, ROAD_MAP = "true_track", "road_map"  # what a predictor may need from the world (Entry.needs)


@dataclass(frozen=True)
class UncertaintyParams(Section):
    """Bounded uncertainty growth of an extrapolating predictor: e_k = base + growth * k."""

    base_m: float = param(0.5, unit="m", ge=0.0, help="uncertainty e_1 - growth at the first predicted slot")
    growth_m_per_slot: float = param(1.0, unit="m/slot", ge=0.0, help="uncertainty growth per predicted slot")
    heading_uncertainty_rad: float = param(0.0, unit="rad", ge=0.0,
                                           help="heading uncertainty sigma added to every slot")

    def check_zone(self, shape: ZoneShape, where: str = "prediction") -> None:
        """ConfigError when the first slot's uncertainty leaves no zone of ``shape``."""
        check_uncertainty(shape, self.base_m + self.growth_m_per_slot, self.heading_uncertainty_rad,
                          f"e1 = {where}.base_m + {where}.growth_m_per_slot")


@dataclass(frozen=True)
class LaneParams(UncertaintyParams):
    """What the predictors along the lanes share: the uncertainty growth and the heading spread."""

    heading_spread: bool = param(True, help="heading uncertainty from the along-road position uncertainty")


@dataclass(frozen=True)
class NoParams(Section):
    """A plug-in without parameters."""


def growing_uncertainty(horizon: int, base_m: float, growth_m_per_slot: float) -> FloatArray:
    """e_k = base + growth * k for k = 1..H [m]."""
    return base_m + growth_m_per_slot * np.arange(1, horizon + 1, dtype=float)


@dataclass
class OraclePredictor:
    """The true future track (perfect prediction); beyond its end the target stands still."""

    track: FloatArray  # (K+1, 3) true poses per slot
    name: str = "oracle"

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        """True poses of slots k+1..k+H (the last pose repeated past the track's end), zero uncertainty.

        Parameters
        ----------
        observation : TargetObservation
            The observation at slot k (only ``slot`` is read).
        horizon : int
            H, the number of slots to predict.

        Returns
        -------
        Prediction
            The poses (H, 3) and zero uncertainties.
        """
        idx = np.minimum(np.arange(observation.slot + 1, observation.slot + 1 + horizon), len(self.track) - 1)
        return Prediction(self.track[idx].copy(), np.zeros(horizon), np.zeros(horizon))


@dataclass
class ConstantVelocityPredictor:
    """Straight-line extrapolation at the measured speed and heading; ignores the map (and heading uncertainty)."""

    slot_s: float = 1.0
    base_m: float = UncertaintyParams.base_m  # uncertainty at the first predicted slot [m]
    growth_m_per_slot: float = UncertaintyParams.growth_m_per_slot  # uncertainty growth [m/slot]
    name: str = "constant-velocity"

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        """Poses of slots k+1..k+H straight ahead at the measured speed, uncertainty growing per slot.

        Parameters
        ----------
        observation : TargetObservation
            The observation at slot k (position, heading, speed).
        horizon : int
            H, the number of slots to predict.

        Returns
        -------
        Prediction
            The poses (H, 3), e_k = base + growth * k and zero heading uncertainty.
        """
        steps = np.arange(1, horizon + 1, dtype=float) * self.slot_s * observation.speed
        poses = np.stack([observation.x + steps * math.cos(observation.heading),
                          observation.y + steps * math.sin(observation.heading),
                          np.full(horizon, observation.heading)], axis=1)
        return Prediction(poses, growing_uncertainty(horizon, self.base_m, self.growth_m_per_slot), np.zeros(horizon))


def _oracle(params: Section, context: PredictionContext) -> Predictor:
    if context.track is None:
        raise ConfigError("predictor 'oracle': this mission has no true target track to read")
    return OraclePredictor(context.track)


def _constant_velocity(params: Section, context: PredictionContext) -> Predictor:
    assert isinstance(params, UncertaintyParams)
    return ConstantVelocityPredictor(context.limits.slot_s, params.base_m, params.growth_m_per_slot)


PREDICTORS.register("oracle", NoParams, _oracle, needs=frozenset({TRUE_TRACK}),
                    summary="the true future track (perfect prediction)")
PREDICTORS.register("constant-velocity", UncertaintyParams, _constant_velocity,
                    summary="straight line at the measured speed and heading, no map")
