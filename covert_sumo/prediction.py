"""Target prediction: the interface and the map-free predictors (paper §II-B, (3)).

A predictor turns the latest observation of the target into poses for the next
slots, each with an uncertainty disc radius that grows by a bounded amount per slot.
The oracle (the paper's perfect-prediction assumption) and a constant-velocity
extrapolation live here; the route-aware predictor needs the road map and lives in
``covert_sumo.sim.predictor``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TargetObservation:
    """Measured target state at the start of a slot."""

    slot: int
    x: float  # [m]
    y: float  # [m]
    heading: float  # phi [rad]
    speed: float  # [m/s]
    extra: dict[str, Any] = field(default_factory=dict)  # e.g. SUMO edge, lane, lane position


@dataclass(frozen=True)
class Prediction:
    """Predicted poses (x [m], y [m], heading [rad]) for slots k+1..k+H and their uncertainty."""

    poses: FloatArray  # (H, 3)
    uncertainty_m: FloatArray  # (H,) disc radius e
    heading_uncertainty_rad: FloatArray  # (H,)


class Predictor(Protocol):
    """Anything with ``predict(observation, horizon) -> Prediction``."""

    name: str

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction: ...


def growing_uncertainty(horizon: int, base_m: float, growth_m_per_slot: float) -> FloatArray:
    """e_k = base + growth * k for k = 1..H [m]."""
    return base_m + growth_m_per_slot * np.arange(1, horizon + 1, dtype=float)


@dataclass
class OraclePredictor:
    """The true future track (perfect prediction); beyond its end the target stands still."""

    track: FloatArray  # (K+1, 3) true poses per slot
    name: str = "oracle"

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        idx = np.minimum(np.arange(observation.slot + 1, observation.slot + 1 + horizon), len(self.track) - 1)
        return Prediction(self.track[idx].copy(), np.zeros(horizon), np.zeros(horizon))


@dataclass
class ConstantVelocityPredictor:
    """Straight-line extrapolation at the measured speed and heading; ignores the map."""

    slot_s: float = 1.0
    base_m: float = 0.5  # uncertainty at the first predicted slot [m]
    growth_m_per_slot: float = 1.0  # uncertainty growth [m/slot]
    name: str = "constant-velocity"

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        steps = np.arange(1, horizon + 1, dtype=float) * self.slot_s * observation.speed
        poses = np.stack([observation.x + steps * math.cos(observation.heading),
                          observation.y + steps * math.sin(observation.heading),
                          np.full(horizon, observation.heading)], axis=1)
        return Prediction(poses, growing_uncertainty(horizon, self.base_m, self.growth_m_per_slot), np.zeros(horizon))
