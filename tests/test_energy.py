"""Rotary-wing power model (Zeng, Xu, Zhang 2019) against the values in SPEC §8."""

import numpy as np
import pytest

from covert_sumo.energy import RotorcraftModel


def test_model_constants_match_the_published_defaults():
    m = RotorcraftModel()
    assert m.blade_profile_power_w == pytest.approx(79.86, abs=0.01)
    assert m.induced_power_w == pytest.approx(88.63, abs=0.01)
    assert m.hover_induced_velocity == pytest.approx(4.03, abs=0.01)
    assert float(m.power_w(0.0)) == pytest.approx(168.5, abs=0.05)


def test_power_dips_then_rises_with_speed():
    m = RotorcraftModel()
    v = np.linspace(0, 30, 301)
    p = m.power_w(v)
    best = v[np.argmin(p)]
    assert 5.0 < best < 15.0 and p[-1] > p[0]
    assert float(m.energy_j(10.0, 2.0)) == pytest.approx(2 * float(m.power_w(10.0)))
