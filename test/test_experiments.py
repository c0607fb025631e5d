"""The offline runner against the real nodes, and the experiments' checks on known data."""

from __future__ import annotations

import gc
from pathlib import Path

import numpy as np

from saip_experiments.analysis import Series, read_bag
from saip_experiments.experiments import EXPERIMENTS, check, held_periods, tank_balance_error
from saip_experiments.offline import run_offline
from saip_experiments.runner import run_scenario
from saip_experiments.scenario import load_scenario, scenario_from_dict
from support.rosproc import REPO_ROOT, isolate_this_process

STEP_AND_CHANGE = {
    "name": "equivalence",
    "duration": 1.0,
    "sim": {"scene_file": str(REPO_ROOT / "config" / "scene.yaml")},
    "controller": {"e_max": 2.0},
    "events": [
        {"t": 0.4, "label": "go", "pose": {"xyz": [0.45, -0.2, 0.45]}},
        {"t": 0.7, "label": "lower", "set": {"e_max": 0.3, "p_max": 0.5}},
    ],
}


def _by_cycle(s: Series, name: str) -> dict[int, np.ndarray]:
    return dict(zip(np.round(s.t * 1000).astype(int).tolist(), s[name], strict=True))


def test_an_offline_run_gives_the_torques_of_a_dds_lockstep_run(tmp_path: Path) -> None:
    """Same core, same world, same per-cycle order: tau_applied equal at every cycle."""
    isolate_this_process()
    scenario = scenario_from_dict(STEP_AND_CHANGE)
    dds = run_scenario(scenario, tmp_path / "dds", "lockstep", on_progress=lambda _: None)
    bag = read_bag(dds.bag)
    recorded = _by_cycle(bag["/torque_command"], "effort")
    first = min(recorded)  # the controller process answered its first state here
    offline = run_offline(scenario, first_answer_cycle=first, on_progress=lambda _: None)
    computed = _by_cycle(offline.series["/torque_command"], "effort")
    assert offline.event_cycles == dds.event_cycles == [("go", 400), ("lower", 700)]
    common = sorted(set(recorded) & set(computed))
    assert len(common) >= 0.95 * len(computed)
    error = {k: float(np.abs(recorded[k] - computed[k]).max()) for k in common}
    differing = [k for k, e in error.items() if e > 1e-9]
    assert not differing, (f"first answered state {first}: {len(differing)} cycles differ, "
                           f"from cycle {differing[0]} on, by up to {max(error.values())}")
    assert max(float(np.abs(recorded[k]).max()) for k in common) > 1.0  # the arm was driven


def test_the_tank_balance_of_an_offline_run_holds_to_rounding() -> None:
    """ΔH_i = −τ_tank,i(k−1)·Δq_i (the tanks' exact booking), read back like a bag."""
    scenario = load_scenario(REPO_ROOT / "config" / "experiments" / "fig6_05_tank_power.yaml")
    run = run_offline(scenario, on_progress=lambda _: None)
    assert tank_balance_error(run.series) <= 1e-9
    # over the whole run, with the tanks at work (else the balance would hold trivially)
    assert len(held_periods(run.series)) >= 0.99 * len(run.series["/saip_controller/state"])
    assert np.ptp(run.series["/saip_controller/state"]["tank_energy"], axis=0).max() > 1e-2


def test_an_offline_run_makes_no_cyclic_garbage_and_leaves_the_collector_as_it_was() -> None:
    """What pausing the collector during a run relies on (`offline._collector_paused`): no
    memory waits for a collection that does not come."""
    scenario = scenario_from_dict({**STEP_AND_CHANGE, "duration": 0.5})
    was_enabled = gc.isenabled()
    try:
        run_offline(scenario, on_progress=lambda _: None)  # what a first run imports and builds
        gc.disable()
        gc.collect()
        run_offline(scenario, on_progress=lambda _: None)
        assert not gc.isenabled()
        gc.set_debug(gc.DEBUG_SAVEALL)  # what a collection finds stays in gc.garbage
        found = gc.collect()  # unreachable objects
        kinds = sorted({type(o).__name__ for o in gc.garbage})
        gc.set_debug(0)
        gc.garbage.clear()
        assert found == 0, f"cyclic garbage of a run: {found} objects, of types {kinds}"
        gc.enable()
        run_offline(scenario, on_progress=lambda _: None)
        assert gc.isenabled()
    finally:
        (gc.enable if was_enabled else gc.disable)()


def test_a_check_records_value_limit_and_verdict() -> None:
    assert check("E_tot ≤ E_max", 0.9, 1.0) == {"name": "E_tot ≤ E_max", "passed": True,
                                                 "value": 0.9, "limit": 1.0}
    assert not check("x ≥ y", 0.5, 1.0, above=True)["passed"]


def test_every_experiment_has_its_scenario_file() -> None:
    for experiment in EXPERIMENTS:
        for variant in experiment.variants:
            scenario = load_scenario(REPO_ROOT / "config" / "experiments" / f"{variant}.yaml")
            assert scenario.name == variant and scenario.duration > 0.0
