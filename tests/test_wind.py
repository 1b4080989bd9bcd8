"""Wind (covert_sumo.wind): the steady wind's vector, the air-mass frame, the Dryden turbulence and bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import refused_mission, refused_run_in_process
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from covert_sumo.wind import (
    DrydenGusts,
    Wind,
    _lateral_model,
    _longitudinal_model,
    air_relative_speed,
    discretise,
    dryden_parameters,
    to_air_frame,
    to_ground_frame,
)


def test_wind_vector_blows_away_from_where_it_comes_from() -> None:
    assert Wind(speed_mps=5.0, from_deg=270.0).velocity_mps == pytest.approx((5.0, 0.0), abs=1e-12)  # a west wind
    assert Wind(speed_mps=5.0, from_deg=0.0).velocity_mps == pytest.approx((0.0, -5.0), abs=1e-12)  # a north wind
    assert Wind().velocity_mps == (0.0, 0.0) and Wind().calm


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(0, 100), st.floats(-20, 20), st.floats(-20, 20))
def test_air_frame_round_trip(x: float, y: float, t: float, wx: float, wy: float) -> None:
    ax, ay = to_air_frame(x, y, t, (wx, wy))
    gx, gy = to_ground_frame(ax, ay, t, (wx, wy))
    assert float(gx) == pytest.approx(x, abs=1e-9) and float(gy) == pytest.approx(y, abs=1e-9)


def test_zone_speed_relative_to_the_air() -> None:
    # a target at 22 m/s eastwards: out of a 20 m/s UAV's reach in calm air, within it with a 5 m/s tail wind
    assert float(air_relative_speed(22.0, 0.0, (0.0, 0.0))) > 20.0
    assert float(air_relative_speed(22.0, 0.0, (5.0, 0.0))) == pytest.approx(17.0)
    assert float(air_relative_speed(18.0, 0.0, (-5.0, 0.0))) == pytest.approx(23.0)  # a head wind: out of reach


def test_dryden_low_altitude_parameters() -> None:
    """MIL-F-8785C low altitude at h = 40 m (131.2 ft), moderate (W20 = 30 kn), computed independently."""
    h = 40.0 / 0.3048
    p = dryden_parameters(40.0, "moderate")
    sigma_w = 0.1 * 30 * 0.514444
    assert p.sigma_w == pytest.approx(sigma_w)
    assert p.sigma_u == p.sigma_v == pytest.approx(sigma_w / (0.177 + 0.000823 * h) ** 0.4)
    assert p.length_w == pytest.approx(40.0)
    assert p.length_u == p.length_v == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * 0.3048)
    assert dryden_parameters(40.0, "none").sigma_u == 0.0
    assert dryden_parameters(40.0, "severe").sigma_u == pytest.approx(1.5 * p.sigma_u)


def _noise_covariance_reference(a: np.ndarray, b: np.ndarray, dt: float, n: int = 4001) -> np.ndarray:
    """Slow obvious Q_d = int_0^dt e^{A s} B B^T e^{A^T s} ds by the trapezoidal rule.

    scipy's expm of the stack of the n matrices A s is each one's expm (the same values as one call per
    node, bit for bit), in one call.
    """
    s = np.linspace(0.0, dt, n)
    e = expm(a * s[:, None, None])
    values = e @ b @ b.T @ np.swapaxes(e, -1, -2)
    return np.asarray(np.trapezoid(values, s, axis=0))


@settings(max_examples=40, deadline=None)
@given(st.floats(0.5, 5.0), st.floats(10.0, 300.0), st.floats(0.5, 30.0), st.floats(0.01, 1.0),
       st.sampled_from(["u", "v"]))
def test_discretisation_matches_the_integral(sigma: float, length: float, airspeed: float, dt: float,
                                             kind: str) -> None:
    a, b, _ = (_longitudinal_model if kind == "u" else _lateral_model)(sigma, length, airspeed)
    phi, q = discretise(a, b, dt)
    np.testing.assert_allclose(phi, expm(a * dt), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(q, _noise_covariance_reference(a, b, dt), rtol=1e-5, atol=1e-12)


@pytest.mark.parametrize("level", ["light", "moderate", "severe"])
def test_dryden_variance_matches_its_intensity(level: str) -> None:
    """A long seeded run (20,000 s at 20 m/s: ~6000 time constants L/V) has the standard's sigma to 5 %."""
    params = dryden_parameters(10.0, level)
    gusts = DrydenGusts(params, 0.1, seed=7)
    samples = np.array([gusts.step(20.0) for _ in range(200_000)])
    np.testing.assert_allclose(samples.std(axis=0), [params.sigma_u, params.sigma_v], rtol=0.05)
    assert abs(samples.mean(axis=0)).max() < 0.1 * params.sigma_u


def test_dryden_longitudinal_correlation_is_first_order() -> None:
    """u's autocorrelation at lag tau is exp(-tau V / L_u), the Dryden form's."""
    params = dryden_parameters(10.0, "moderate")
    gusts = DrydenGusts(params, 0.1, seed=3)
    u = np.array([gusts.step(20.0)[0] for _ in range(200_000)])
    time_constant_s = params.length_u / 20.0
    lag = round(time_constant_s / 0.1)  # one time constant
    rho = float(np.mean(u[:-lag] * u[lag:]) / np.mean(u * u))
    assert rho == pytest.approx(math.exp(-lag * 0.1 / time_constant_s), abs=0.05)


def test_same_seed_same_gusts() -> None:
    params = dryden_parameters(40.0, "moderate")

    def run(seed: int) -> bytes:
        gusts = DrydenGusts(params, 0.1, seed)
        return np.array([gusts.step(5.0 + i % 7) for i in range(500)]).tobytes()

    assert run(1) == run(1) and run(1) != run(2)


@pytest.mark.parametrize(("values", "key", "accepted"), [
    ({"wind.speed_mps": 20.0}, "wind.speed_mps", "below the UAV's uav.v_max = 20 m/s"),
    ({"wind.speed_mps": -1.0}, "speed_mps", ">= 0"),
    ({"wind.turbulence": "storm"}, "turbulence", "none, light, moderate, severe"),
    ({"wind.turbulence": "light"}, "wind.turbulence", "control.mode = 'tracking'"),
    ({"control.gnss_sigma_m": -0.1}, "gnss_sigma_m", ">= 0"),
    ({"control.heading_sigma_rad": -0.1}, "heading_sigma_rad", ">= 0"),
    ({"control.camera_sigma_m": -1.0}, "camera_sigma_m", ">= 0"),
    ({"control.mode": "pid"}, "mode", "exact, tracking"),
    ({"planner.speed_margin": 0.5}, "speed_margin", "< 0.5"),
    ({"planner.turn_margin": -0.01}, "turn_margin", ">= 0"),
    ({"planner.bearing_margin": 0.7}, "bearing_margin", "< 0.5"),
])
def test_bad_input_is_refused_naming_the_key(values: dict[str, object], key: str, accepted: str) -> None:
    text = refused_mission(values)
    assert key in text and accepted in text


@pytest.mark.parametrize(("flags", "key"), [
    (["--wind", "25"], "wind.speed_mps"),
    (["--turbulence", "storm"], "turbulence"),
    (["--planner-speed-margin", "0.5"], "speed_margin"),
    (["--control-gnss-sigma-m", "-1"], "gnss_sigma_m"),
])
def test_bad_flags_exit_2_in_one_line(flags: list[str], key: str, tmp_path: Path,
                                      capfd: pytest.CaptureFixture[str]) -> None:
    assert key in refused_run_in_process(capfd, tmp_path, *flags)


def test_gusts_are_a_frozen_field_of_the_air_distance_flown() -> None:
    """The same seed at 10 m/s with 0.1 s steps and at 20 m/s with 0.05 s steps: 1 m per step, the same gusts."""
    params = dryden_parameters(40.0, "moderate")
    slow, fast = DrydenGusts(params, 0.1, seed=5), DrydenGusts(params, 0.05, seed=5)
    np.testing.assert_allclose([slow.step(10.0) for _ in range(500)], [fast.step(20.0) for _ in range(500)],
                               rtol=1e-9, atol=1e-12)


def test_a_change_of_airspeed_does_not_make_the_gust_jump() -> None:
    """Airspeed switching between 2 and 20 m/s every 5 s: a step's change of v is no larger at a switch.

    (The time-domain lateral filter, its state kept across a change of L/V, jumps there by several sigma.)
    """
    params = dryden_parameters(40.0, "moderate")
    gusts = DrydenGusts(params, 0.1, seed=11)
    speeds = [2.0 if (i // 50) % 2 else 20.0 for i in range(100_000)]
    v = np.array([gusts.step(s)[1] for s in speeds])
    change = np.abs(np.diff(v))
    switch = np.array([speeds[i + 1] != speeds[i] for i in range(len(speeds) - 1)])
    steady_fast = np.array([speeds[i + 1] == speeds[i] == 20.0 for i in range(len(speeds) - 1)])
    assert switch.sum() > 1000
    assert float(change[switch].mean()) < 1.5 * float(change[steady_fast].mean())
    assert float(change.max()) < params.sigma_v


def test_wind_axis_is_where_the_air_moves_to() -> None:
    assert Wind(5.0, 270.0).axis == pytest.approx((1.0, 0.0), abs=1e-12)
    assert Wind(0.0, 0.0).axis == pytest.approx((0.0, -1.0), abs=1e-12)  # defined in calm air too (turbulence)
    speed, from_deg = 7.0, 123.0
    assert np.multiply(Wind(speed, from_deg).axis, speed) == pytest.approx(Wind(speed, from_deg).velocity_mps)


def test_the_report_sets_the_ten_seed_wind_tables_after_the_study(tmp_path) -> None:
    """REPORT's wind section: the study's tables, then those over seeds 1-10 where results/wind-seeds has them."""
    from covert_sumo.studies.report.sections import section_wind

    assert section_wind(tmp_path)[0][2].startswith("Not measured")
    (tmp_path / "wind").mkdir()
    (tmp_path / "wind" / "wind.md").write_text("| three seeds |\n", encoding="utf-8")
    lines = section_wind(tmp_path)[0]
    assert "| three seeds |" in lines and not any(line.startswith("Over seeds 1–10") for line in lines)
    (tmp_path / "wind-seeds").mkdir()
    (tmp_path / "wind-seeds" / "wind.md").write_text("| ten seeds |\n", encoding="utf-8")
    lines = section_wind(tmp_path)[0]
    assert lines.index("| three seeds |") < lines.index("| ten seeds |")
    assert any(line.startswith("Over seeds 1–10") for line in lines)
