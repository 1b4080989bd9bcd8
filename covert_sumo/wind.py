"""Wind: a steady wind, seeded Dryden turbulence, and the air-mass frame the planner plans in (SPEC §10).

**Steady wind.** ``Wind.speed_mps`` blowing from ``Wind.from_deg`` (meteorological: degrees
clockwise from north, the direction it comes *from*; the network's +x is east, +y north), so the
wind vector is w = -speed (sin from, cos from) [m/s]. Ground velocity = air velocity + w. In the
air-mass frame p_a = p - w (t - t0) the UAV is the unicycle (1) with airspeed nu <= Vmax and
air-relative turn rate <= Wmax, and the target moves as q_a = q - w (t - t0). Zone membership,
d and alpha depend only on p - q = p_a - q_a, so the planner plans in that frame with the
predicted target poses shifted by -w k delta (:func:`to_air_frame`), the exact one-slot solver
applies as it is, and the ground track is the air path plus the drift w (t - t0). The length
term of the objective and the energy use the airspeed.

**Where a wind makes a zone unreachable.** A wind of Vmax or more is refused
(:meth:`check_wind`): the UAV could not hold its position over the ground, let alone behind a
target. Below that, a zone whose centre moves at ground velocity u is out of reach when it moves
faster than Vmax relative to the air, |u - w| > Vmax (:func:`air_relative_speed`): a head wind
(w against u) makes a target that the UAV could follow in calm air too fast, a tail wind lets it
follow a faster one. The metrics classify such slots as physics (``zone-faster-than-vmax``).

**Turbulence** (:class:`DrydenGusts`): the Dryden forms of MIL-F-8785C §3.7 (atmospheric
disturbances) and MIL-HDBK-1797 (the same low-altitude model), as implemented e.g. by MATLAB's
Aerospace Blockset "Dryden Wind Turbulence Model". At low altitude (h < 1000 ft, h in ft, at least 10 ft):

    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2                 [ft]
    sigma_w = 0.1 W20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4

with W20, the wind speed at 20 ft, 15 kn (light), 30 kn (moderate) or 45 kn (severe). For a
vehicle flying at airspeed V through the frozen field, the longitudinal and lateral components
have the spectra (one-sided, over omega [rad/s], unit white noise in)

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2

whose variances are exactly sigma_u^2 and sigma_v^2. The planner is horizontal, so only the two
horizontal components are generated; w (vertical) is not. At low altitude the turbulence axes are
the mean wind's (MIL-F-8785C, MIL-HDBK-1797; MATLAB's block turns them into body axes with the
vehicle's attitude): u along the horizontal mean wind (``Wind.axis``, the direction the air moves
to, also in calm air with turbulence), v across it to the right; so a turning UAV does not turn
its gust with it. The spectra are those of a frozen field (Taylor's hypothesis) flown through at
V, omega = V Omega, Omega the spatial frequency [rad/m]: the filters run over the air distance
flown, in their spatial form (time constant L/V becomes the length L, unit white noise per metre),
each step of the controller advancing them by V dt. At constant V this is the time-domain form
above; when V changes the field is flown through faster or slower and the gust never jumps (the
time-domain lateral filter's state, scaled by L/V, would). Each filter is discretised exactly for
the step's distance (the state transition e^{A ds} and the noise covariance by Van Loan's
method), and starts from its stationary distribution, so the variance is sigma^2 from the first
step. V is the UAV's airspeed, floored at :data:`MIN_TURBULENCE_AIRSPEED_MPS` (a hovering
multicopter moves through the field slowly, never not at all) and rounded to 0.1 m/s, so the
discretisations are cached. Seeded: the same seed gives the same gusts.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.linalg import expm, solve_continuous_lyapunov

from .errors import ConfigError
from .params import Section, param

FloatArray = npt.NDArray[np.float64]

TURBULENCE_LEVELS = ("none", "light", "moderate", "severe")
W20_KNOTS = {"light": 15.0, "moderate": 30.0, "severe": 45.0}  # MIL-F-8785C: wind speed at 20 ft [kn]
KNOT_MPS = 0.514444  # [m/s] per knot
FOOT_M = 0.3048  # [m] per foot
MIN_LOW_ALTITUDE_FT, MAX_LOW_ALTITUDE_FT = 10.0, 1000.0  # the low-altitude model's range [ft]
MIN_TURBULENCE_AIRSPEED_MPS = 1.0  # floor of V in the filters' time constants L/V [m/s]
_AIRSPEED_STEP_MPS = 0.1  # V is rounded to this for the cached discretisation [m/s]


@dataclass(frozen=True)
class Wind(Section):
    """A steady wind and the turbulence level (module docstring)."""

    speed_mps: float = param(0.0, unit="m/s", ge=0.0, flag="--wind",
                             help="steady wind speed (below the UAV's Vmax; 0: calm air)")
    from_deg: float = param(0.0, unit="deg", ge=0.0, lt=360.0, flag="--wind-from",
                            help="direction the wind blows from, clockwise from north (network +y)")
    turbulence: str = param("none", choices=TURBULENCE_LEVELS, flag="--turbulence",
                            help="Dryden turbulence at the flight height (MIL-F-8785C low-altitude: W20 15, 30, "
                                 "45 kn); needs control.mode = tracking")

    @property
    def velocity_mps(self) -> tuple[float, float]:
        """The wind vector w (x, y) [m/s], where the air moves to."""
        if self.speed_mps == 0.0:
            return 0.0, 0.0
        bearing = math.radians(self.from_deg)
        return -self.speed_mps * math.sin(bearing), -self.speed_mps * math.cos(bearing)

    @property
    def axis(self) -> tuple[float, float]:
        """Unit vector (x, y) of where the air moves to, -(sin from, cos from): the low-altitude turbulence's u axis."""
        bearing = math.radians(self.from_deg)
        return -math.sin(bearing), -math.cos(bearing)

    @property
    def calm(self) -> bool:
        """No steady wind and no turbulence."""
        return self.speed_mps == 0.0 and self.turbulence == "none"

    def check_wind(self, v_max: float, v_max_key: str = "uav.v_max") -> None:
        """Refuse a steady wind of Vmax or more (the UAV could not hold its ground); ConfigError naming the keys."""
        if self.speed_mps >= v_max:
            raise ConfigError(f"wind.speed_mps = {self.speed_mps!r}: accepted is a wind below the UAV's "
                              f"{v_max_key} = {v_max:g} m/s (at Vmax or more it cannot hold its position over the "
                              "ground)")


def to_air_frame(x: npt.ArrayLike, y: npt.ArrayLike, t_s: npt.ArrayLike,
                 wind_mps: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    """Ground points (x, y) [m] at times t_s [s] after the frame's origin, in the air-mass frame: p - w t."""
    t = np.asarray(t_s, dtype=float)
    return np.asarray(x, dtype=float) - wind_mps[0] * t, np.asarray(y, dtype=float) - wind_mps[1] * t


def to_ground_frame(x: npt.ArrayLike, y: npt.ArrayLike, t_s: npt.ArrayLike,
                    wind_mps: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    """Air-mass points (x, y) [m] at times t_s [s] after the frame's origin, over the ground: p_a + w t."""
    t = np.asarray(t_s, dtype=float)
    return np.asarray(x, dtype=float) + wind_mps[0] * t, np.asarray(y, dtype=float) + wind_mps[1] * t


def air_relative_speed(vx_mps: npt.ArrayLike, vy_mps: npt.ArrayLike, wind_mps: tuple[float, float]) -> FloatArray:
    """|u - w| [m/s]: the speed of a point moving at ground velocity u relative to the air.

    A zone is out of reach when this exceeds Vmax.
    """
    return np.hypot(np.asarray(vx_mps, dtype=float) - wind_mps[0], np.asarray(vy_mps, dtype=float) - wind_mps[1])


@dataclass(frozen=True)
class DrydenParameters:
    """Low-altitude Dryden intensities [m/s] and scale lengths [m] (module docstring)."""

    sigma_u: float
    sigma_v: float
    sigma_w: float
    length_u: float
    length_v: float
    length_w: float


def dryden_parameters(altitude_m: float, level: str) -> DrydenParameters:
    """MIL-F-8785C low-altitude intensities and scales at ``altitude_m`` (clamped to 10..1000 ft) for ``level``."""
    if level not in TURBULENCE_LEVELS:
        raise ConfigError(f"turbulence = {level!r}: accepted are {', '.join(TURBULENCE_LEVELS)}")
    h_ft = min(max(altitude_m / FOOT_M, MIN_LOW_ALTITUDE_FT), MAX_LOW_ALTITUDE_FT)
    base = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * W20_KNOTS.get(level, 0.0) * KNOT_MPS
    sigma_uv = sigma_w / base ** 0.4
    length_uv = h_ft / base ** 1.2 * FOOT_M
    return DrydenParameters(sigma_uv, sigma_uv, sigma_w, length_uv, length_uv, h_ft * FOOT_M)


def _longitudinal_model(sigma: float, length_m: float, airspeed_mps: float) -> tuple[FloatArray, FloatArray,
                                                                                       FloatArray]:
    """(A, B, C) of H_u driven by two-sided unit white noise: x' = -x/T + sigma sqrt(2/T) n, y = x (var. sigma^2)."""
    tc = length_m / airspeed_mps
    return np.array([[-1.0 / tc]]), np.array([[sigma * math.sqrt(2.0 / tc)]]), np.array([[1.0]])


def _lateral_model(sigma: float, length_m: float, airspeed_mps: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, B, C) of H_v driven by two-sided unit white noise (controllable form; variance sigma^2).

    K (1 + sqrt(3) T s) / (1 + T s)^2 with K = sigma sqrt(T): (1/2pi) int |H|^2 d omega = K^2 / T.
    """
    tc = length_m / airspeed_mps
    gain = sigma * math.sqrt(tc)
    a = np.array([[0.0, 1.0], [-1.0 / tc ** 2, -2.0 / tc]])
    return a, np.array([[0.0], [1.0]]), np.array([[gain / tc ** 2, gain * math.sqrt(3.0) / tc]])


def discretise(a: FloatArray, b: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Exact discretisation of x' = A x + B n (n two-sided unit white noise): (e^{A dt}, Q_d) by Van Loan's method."""
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a
    block[:n, n:] = b @ b.T
    block[n:, n:] = a.T
    e = expm(block * dt_s)
    phi = e[n:, n:].T
    return phi, phi @ e[:n, n:]


@functools.lru_cache(maxsize=4096)
def _filter(kind: str, sigma: float, length_m: float, airspeed_mps: float,
            dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(Phi, sqrt(Q_d), C, sqrt(P_stationary)) of one component's filter at one airspeed over one step.

    :class:`DrydenGusts` calls it in the spatial form: airspeed 1 m/s over a "step" of the
    distance flown [m].
    """
    a, b, c = (_longitudinal_model if kind == "u" else _lateral_model)(sigma, length_m, airspeed_mps)
    phi, q = discretise(a, b, dt_s)
    stationary = solve_continuous_lyapunov(a, -b @ b.T)
    return phi, _sqrt_psd(q), c, _sqrt_psd(stationary)


def _sqrt_psd(m: FloatArray) -> FloatArray:
    """S with S S^T = m for a symmetric positive semi-definite m (eigenvalues below 0 from rounding clipped)."""
    values, vectors = np.linalg.eigh(0.5 * (m + m.T))
    return np.asarray(vectors * np.sqrt(np.maximum(values, 0.0)), dtype=np.float64)


class DrydenGusts:
    """Seeded horizontal Dryden gusts (u along the mean wind's axis, v across it to the right) [m/s].

    The filters run over the air distance flown (module docstring): a step of ``dt_s`` at airspeed
    V advances them by V dt, so the gust is a frozen field of the air mass that a change of
    airspeed moves through faster or slower, never a jump.
    """

    def __init__(self, params: DrydenParameters, dt_s: float, seed: int) -> None:
        self.params, self.dt_s = params, dt_s
        self._rng = np.random.default_rng(seed)
        self._state: dict[str, FloatArray] = {}

    def _component(self, kind: str, sigma: float, length_m: float, distance_m: float) -> float:
        phi, q_chol, c, p_chol = _filter(kind, sigma, length_m, 1.0, distance_m)  # 1 m/s for 1 m: the spatial form
        state = self._state.get(kind)
        if state is None:
            state = p_chol @ self._rng.standard_normal(phi.shape[0])  # stationary start
        else:
            state = phi @ state + q_chol @ self._rng.standard_normal(phi.shape[0])
        self._state[kind] = state
        return float((c @ state)[0])

    def step(self, airspeed_mps: float) -> tuple[float, float]:
        """The gust (u, v) [m/s] for the next step of ``dt_s`` at airspeed ``airspeed_mps``."""
        if self.params.sigma_u == 0.0:
            return 0.0, 0.0
        v = max(round(airspeed_mps / _AIRSPEED_STEP_MPS) * _AIRSPEED_STEP_MPS, MIN_TURBULENCE_AIRSPEED_MPS)
        p, distance_m = self.params, v * self.dt_s
        return (self._component("u", p.sigma_u, p.length_u, distance_m),
                self._component("v", p.sigma_v, p.length_v, distance_m))
