"""Damping injection and compensation terms of (3.18)."""

from __future__ import annotations

import numpy as np
import pytest

from saip_controller.core import (
    GravityCompensation,
    coriolis_compensation_torque,
    damping_torque,
    gravity_compensation_torque,
)


def test_damping_only_dissipates(rng: np.random.Generator) -> None:
    for _ in range(50):
        b = rng.uniform(0.0, 10.0, 7)
        qd = rng.normal(size=7)
        beta = rng.uniform(1.0, 5.0)
        tau = damping_torque(b, qd, beta)
        np.testing.assert_allclose(tau, -beta * b * qd)
        assert tau @ qd <= 0.0


@pytest.mark.parametrize("mode", list(GravityCompensation))
def test_gravity_is_sent_only_when_the_controller_compensates_it(
    mode: GravityCompensation,
) -> None:
    G = np.arange(7.0)
    expected = G if mode is GravityCompensation.CONTROLLER else np.zeros(7)
    np.testing.assert_array_equal(gravity_compensation_torque(G, mode), expected)


def test_coriolis_compensation_switch() -> None:
    Cqd = np.linspace(-1.0, 1.0, 7)
    np.testing.assert_array_equal(coriolis_compensation_torque(Cqd, True), Cqd)
    np.testing.assert_array_equal(coriolis_compensation_torque(Cqd, False), np.zeros(7))
