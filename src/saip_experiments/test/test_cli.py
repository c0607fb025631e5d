"""The experiments' and the demo's command lines: a bad name or scenario is refused before
anything starts, and a failed check fails the command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from saip_experiments import demo, experiments


def test_an_unknown_experiment_is_refused_with_the_known_ones(
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        experiments.main(["fig6_01", "fig9_99"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "unknown experiment fig9_99" in err and "fig6_01," in err and "fig6_06_07" in err


def test_a_failed_check_fails_the_command_and_is_named(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    def one_failed(experiment: experiments.Experiment, offline: bool) -> list[dict[str, Any]]:
        return [{"scenario": experiment.variants[0],
                 "checks": [{"name": "E_tot <= E_max", "passed": True},
                            {"name": "tank never empty", "passed": False}]}]

    monkeypatch.setattr(experiments, "run_experiment", one_failed)
    monkeypatch.setattr(experiments, "OUT", tmp_path)
    monkeypatch.setattr(experiments, "write_report", lambda out: out / "REPORT.md")
    monkeypatch.setattr(experiments, "_own_domain", lambda: None)
    name = experiments.EXPERIMENTS[0].name
    assert experiments.main([name]) == 1
    out, err = capsys.readouterr()
    variant = experiments.EXPERIMENTS[0].variants[0]
    assert f"{variant}: 1/2 checks passed; FAILED: ['tank never empty']" in out
    assert f"1 checks FAILED: {variant}: tank never empty" in err


def test_a_scenario_the_nodes_would_refuse_is_refused_before_the_demo_starts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "typo.yaml"
    scenario.write_text("duration: 1.0\ncontroller: {e_mx: 1.0}\n")
    with pytest.raises(SystemExit) as info:
        demo.main(["--scenario", str(scenario), "--out", str(tmp_path / "out")])
    assert info.value.code == 2
    assert "controller.e_mx: not a parameter of the controller node" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
