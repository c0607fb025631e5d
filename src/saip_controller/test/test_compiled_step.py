"""The compiled step (`compiled_step`) against the plain form, field by field.

Both run the same states side by side, each with its own tanks, over runs whose parameters
drive every branch: λ < 1, μ < 1, β > 1, α < 1, saturated limits, depleted tanks in either
mode, full tanks dissipating, the tanks bypassed, gravity by the controller. The two forms
differ only in the order of a few sums (matrix products as loops), so they agree to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_configuration
from numpy.typing import NDArray

from saip_controller.core import (
    JointReference,
    RobotModel,
    SaipController,
    SaipOutput,
    SaipParameters,
    SaipTarget,
    apply_changes,
    compiled_step,
)

_DRAINING = {"tank_energy_initial": (0.052,) * 7, "stiffness_translational": (3000.0,) * 3,
             "e_max": 20.0, "p_max": 50.0}
_TIGHT = (6.0, 6.0, 4.0, 4.0, 2.0, 1.0, 0.5)
RUNS: dict[str, dict[str, object]] = {
    "defaults": {},
    "low limits": {"e_max": 0.3, "p_max": 0.2},
    "low power limit": {"p_max": 0.05, "e_max": 20.0},
    "hard tanks running dry": {**_DRAINING, "tank_mode": "hard"},
    "smooth tanks running dry": _DRAINING,
    "tanks just above ε": {**_DRAINING, "tank_energy_initial": (0.003,) * 7,
                           "tank_epsilon": 0.001},
    "small full tanks": {"tank_energy_max": (0.06,) * 7, "tank_energy_initial": (0.06,) * 7},
    "gravity by the controller, tight limits": {
        "gravity_compensation": "controller", "torque_limits": _TIGHT},
    "tight limits": {"torque_limits": (3.0, 3.0, 2.0, 2.0, 1.0, 0.5, 0.2)},
    "no tanks": {"tanks_enabled": False, "e_max": 0.5},
    "no limits": {"energy_limit_enabled": False, "power_limit_enabled": False},
    "no Coriolis, unlimited feedforward scale": {
        "coriolis_compensation_enabled": False, "feedforward_energy_limited": False},
}

FIELDS = SaipOutput._fields


def _assert_same(compiled: SaipOutput, plain: SaipOutput, where: str) -> None:
    for name in FIELDS:
        a, b = getattr(compiled, name), getattr(plain, name)
        if np.asarray(b).dtype == bool:
            assert np.asarray(a).dtype == bool, f"{where}: {name}"
            np.testing.assert_array_equal(a, b, err_msg=f"{where}: {name}")
        else:
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-11, err_msg=f"{where}: {name}")


def _run(model: RobotModel, rng: np.random.Generator, changes: dict[str, object],
         steps: int = 400) -> list[SaipOutput]:
    """Steps both forms along one random motion, with jumps of the target and of q̇; returns
    the compiled form's outputs after checking each against the plain one."""
    parameters = apply_changes(SaipParameters(), changes)
    compiled = SaipController(model, parameters)
    plain = SaipController(model, parameters, compiled=False)
    assert compiled.compiled and not plain.compiled
    q = random_configuration(rng, model)
    qd = np.zeros(7)
    outputs = []
    target = SaipTarget(model.compute(q, qd).H_t0)
    for k in range(steps):
        if k % 50 == 0:  # a new target, up to some 30 cm away
            H = model.compute(q + rng.normal(0.0, 0.4, 7), qd).H_t0
            target = SaipTarget(H)
        qd = qd + rng.normal(0.0, 0.3, 7) if k % 40 else rng.normal(0.0, 1.5, 7)
        q = q + 1e-3 * qd
        out_c = compiled.step(q, qd, target, 1e-3)
        out_p = plain.step(q, qd, target, 1e-3)
        _assert_same(out_c, out_p, f"step {k}")
        outputs.append(out_c)
    return outputs


@pytest.mark.parametrize("run", RUNS)
def test_the_compiled_step_equals_the_plain_form(
    run: str, robot_model: RobotModel, rng: np.random.Generator
) -> None:
    outputs = _run(robot_model, rng, RUNS[run])
    assert all(not o.tau_applied.flags.writeable and not o.tank_energy.flags.writeable
               for o in outputs)


def _gated(o: SaipOutput) -> NDArray[np.bool_]:
    """Joints whose torque only the tanks changed: nonzero, not limited, and no clamp."""
    return (o.tau_desired != 0.0) & ~o.torque_saturated & (o.power_scale == 1.0)


def test_the_runs_visit_every_branch(robot_model: RobotModel, rng: np.random.Generator) -> None:
    """Without this the equality above could hold for branches never taken."""
    seen = {name: _run(robot_model, rng, changes, steps=200) for name, changes in RUNS.items()}
    every = [o for outputs in seen.values() for o in outputs]
    assert any(o.stiffness_scale < 1.0 for o in every)  # λ
    assert any(o.feedforward_scale < 1.0 for o in every)  # μ
    assert any(o.damping_scale > 1.0 for o in every)  # β
    # α with the tanks on, which then book the scaled torque
    assert any(o.power_scale < 1.0 for name, outputs in seen.items() if name != "no tanks"
               for o in outputs)
    assert any(o.torque_saturated.any() for o in every)
    assert any(o.tank_dissipated.any() for o in seen["small full tanks"])
    # (4.9) at a depleted tank: the torque passes where energy flows back, else it is cut
    # (hard) or faded (smooth); a tank above ε caps a torque that would overdraw it
    for mode in ("hard", "smooth"):
        outputs = seen[f"{mode} tanks running dry"]
        depleted = [(o, _gated(o) & o.tank_depleted) for o in outputs]
        assert any((at & (o.tau_tank == o.tau_desired)).any() for o, at in depleted), mode
        if mode == "hard":
            assert any((at & (o.tau_tank == 0.0)).any() for o, at in depleted)
        else:
            assert any((at & (o.tau_tank != 0.0) & (np.abs(o.tau_tank) < np.abs(o.tau_desired))
                        ).any() for o, at in depleted)
    assert any((_gated(o) & ~o.tank_depleted & (np.abs(o.tau_tank) < np.abs(o.tau_desired))
                ).any() for o in seen["tanks just above ε"])
    # gravity cut at the limits (the tanks then count the gravity left uncompensated)
    assert any(np.isclose(np.abs(o.tau_gravity), _TIGHT).any()
               for o in seen["gravity by the controller, tight limits"])


def test_a_run_switching_between_the_forms_books_one_ledger(
    robot_model: RobotModel, rng: np.random.Generator
) -> None:
    """A fault (which the compiled form does not cover) switched on and off mid-run, then the
    tanks bypassed and back: the controller moves between the forms and paths, and its tanks
    stay those of an all-plain run."""
    default = SaipParameters()
    sets = {50: (apply_changes(default, {"fault_negative_damping": (0.0, 0.0, 2.0, 0.0, 0.0,
                                                                    0.0, 0.0)}), False),
            150: (default, True), 250: (apply_changes(default, {"tanks_enabled": False}), True),
            350: (default, True)}
    compiled = SaipController(robot_model)
    plain = SaipController(robot_model, compiled=False)
    q = random_configuration(rng, robot_model)
    target = SaipTarget(robot_model.compute(q + 0.2, np.zeros(7)).H_t0)
    for k in range(450):
        if k in sets:
            parameters, runs_compiled = sets[k]
            for c in (compiled, plain):
                c.set_parameters(parameters)
            assert compiled.compiled is runs_compiled
        qd = rng.normal(0.0, 0.5, 7)
        q = q + 1e-3 * qd
        _assert_same(compiled.step(q, qd, target, 1e-3), plain.step(q, qd, target, 1e-3),
                     f"step {k}")


def test_what_the_compiled_form_does_not_cover(robot_model: RobotModel) -> None:
    """Coupling stiffness and an injected fault take the plain form; so does a step with a
    joint reference or an upper-layer torque (checked by the step, per call)."""
    p = SaipParameters()
    assert compiled_step.covers(p, has_coupling=False)
    assert not compiled_step.covers(p, has_coupling=True)
    assert not compiled_step.covers(
        apply_changes(p, {"fault_negative_damping": (0.0,) * 6 + (1.0,)}), has_coupling=False)
    q, qd = np.full(7, 0.3), np.full(7, 0.2)
    H = robot_model.compute(q, qd).H_t0
    reference = JointReference(r=q, rd=qd, rdd=np.zeros(7))
    with_feedforward = apply_changes(p, {"feedforward_enabled": True})
    for parameters, target, extra in (
        (with_feedforward, SaipTarget(H, reference), None),
        (p, SaipTarget(H), np.full(7, 0.5)),
    ):
        compiled = SaipController(robot_model, parameters)
        plain = SaipController(robot_model, parameters, compiled=False)
        for _ in range(3):
            _assert_same(compiled.step(q, qd, target, 1e-3, extra),
                         plain.step(q, qd, target, 1e-3, extra), "uncovered")
