"""The report reads declarations and resolved parameters, never controller or variant names."""

from __future__ import annotations

import csv
import json

import pytest

from haic_mj import SCENARIO_DIR, report
from haic_mj.controllers.polar import Polar
from haic_mj.report.data import counter_columns, scenario_variants
from haic_mj.report.figures import _reference_lines
from haic_mj.scenario import load_scenario
from haic_mj.signals import SignalSpec


class CountingPolar(Polar):
    """An out-of-tree controller (by dotted path) with a per-attempt counter of its own."""

    signal_specs = (*Polar.signal_specs, SignalSpec("replans", kind="counter"))


PLUGIN = "tests.test_report:CountingPolar"


def _arena(controllers: str):
    return load_scenario(SCENARIO_DIR / "thesis_arena.yaml", [f"controllers={controllers}"])


def _arena_rows(name: str, reached: int) -> list[dict]:
    """50 attempts (10 laps of 5 goals) of variant ``name``, the first ``reached`` reached."""
    return [
        {"variant": name, "controller": name, "lap": 1 + i // 5, "goal": 1 + i % 5,
         "reached": i < reached, "x_N": 0.001, "y_N": 0.01, "theta_N": 0.02}
        for i in range(50)
    ]  # fmt: skip


def test_counter_columns_come_from_the_declared_signals():
    assert counter_columns("mpc") == ("solver_failures",)
    assert counter_columns("haic") == ()
    assert counter_columns(PLUGIN) == ("replans",)
    assert counter_columns("no.such.module:Controller") == ()


def test_compare_table_totals_every_declared_counter(tmp_path):
    rows = [
        {"variant": v, "run": r, "lap": 1, "goal": 1, "J": j, "replans": n}
        for v, r, j, n in (("a", 0, 1.0, 2), ("a", 1, 3.0, 1), ("b", 0, 2.0, None),
                           ("b", 1, 2.0, None))
    ]  # fmt: skip
    with open(tmp_path / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: "" if v is None else v for k, v in r.items()} for r in rows)
    timing = "variant,step_us_median,step_us_p95\na,10,20\nb,1,2\n"
    (tmp_path / "timing.csv").write_text(timing)
    summary = {
        "scenario": "plugin",
        "variants": {"a": {"controller": PLUGIN}, "b": {"controller": "haic"}},
        "resolved": {"report": {"figures": ["compare"]}},
    }
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    lines = report.extra_tables(tmp_path).splitlines()
    assert lines[1].split()[0] == "a" and lines[1].endswith("replans 3")
    assert lines[2].split()[0] == "b" and "replans" not in lines[2]
    assert "  a < b: 1/2" in lines


def test_arena_comparison_reads_eps_and_algorithm_from_parameters():
    sc = _arena(
        "[{type: haic, label: steady, params: {eps: 0.05}},"
        " {type: haic, label: reset, params: {eps: 0.005, reset_on_goal: true}},"
        " {type: haic, label: haic eps=0.05, params: {eps: 0.01}},"
        " {type: robust_haic, label: careful, params: {eps: 0.005}}]"
    )
    variants = {v.name: v for v in sc.variants}
    assert list(variants) == ["steady", "reset", "haic eps=0.05", "careful"]
    rows = [r for n in variants for r in _arena_rows(n, 50)]
    text = report.arena_table(rows, variants)
    assert "steady: 50/50 reached (thesis 50/50): as in the thesis" in text
    assert "reset: Algorithm 3 was not run on the robot in the thesis" in text
    assert "careful: 50/50 reached (thesis 30/50): NOT reproduced" in text
    assert "haic eps=0.05: traj-1 10/10" in text  # in the table ...
    assert "haic eps=0.05: 50/50" not in text  # ... but its eps is 0.01: not compared
    assert "steady: 50/50" not in report.arena_table(rows)  # no parameters, no comparison


def test_variants_are_rebuilt_from_the_resolved_scenario():
    sc = _arena("[{type: haic, label: plain, grid: {eps: [0.05, 0.005]}}]")
    variants = scenario_variants({"resolved": sc.resolved()})
    assert {n: v.params.eps for n, v in variants.items()} == {
        "plain eps=0.05": 0.05,
        "plain eps=0.005": 0.005,
    }
    assert scenario_variants({"resolved": {"dt": "not a number"}}) == {}


def test_noise_figure_draws_the_reference_lines_the_controller_declares():
    sc = _arena(f"[{{type: haic, params: {{eps: 0.02}}}}, {{type: '{PLUGIN}'}}]")
    haic, plugin = sc.variants
    assert [(line.label, line.value) for line in _reference_lines(haic, "n")] == [("ε", 0.02)]
    assert _reference_lines(plugin, "n") == []
    assert _reference_lines(None, "n") == []


@pytest.mark.parametrize("share", [0.0, 1.0])
def test_robustness_lists_every_controllers_medium_shortfall(share):
    rows = [
        {"controller": c, "disturbance": "push", "level": "medium", "reached": ok,
         "t_reached": 1.0 if ok else None, "x_N": 0.0, "y_N": 0.0, "x_end": 0.1, "y_end": 0.0}
        for c, ok in (("plain", share == 1.0), ("other", True))
    ]  # fmt: skip
    text = report.robustness_table(rows, wall_s=1.0)
    short = "push (0%, best 100%)" if share == 0.0 else "none"
    assert f"plain below 95 % at medium where some controller succeeds: {short}" in text
    assert "other below 95 % at medium where some controller succeeds: none" in text
    assert text.endswith("suite wall time: 1.0 s")
