"""The report reads declarations and resolved parameters, never controller or variant names;
its tables give every rate and median an interval and mark only significant differences."""

from __future__ import annotations

import csv
import json

import pytest

from haic_mj import SCENARIO_DIR, report, stats
from haic_mj.controllers.polar import Polar
from haic_mj.report.cells import markdown_table, median_cell, rate_cell
from haic_mj.report.data import counter_columns, scenario_variants
from haic_mj.report.figures import _aggregates_figure, _reference_lines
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
    rows = _table_rows(report.extra_tables(tmp_path))
    assert rows[0] == ["a", "10.0", "20.0", "replans 3"]
    assert rows[1] == ["b", "1.0", "2.0", "-"]
    # J of a lower on one shared start of two, higher on the other: no evidence either way.
    assert rows[2] == ["a < b", "1/2", "50 % [9, 91]", "1"]


def _table_rows(text: str) -> list[list[str]]:
    """The body rows of every markdown table in ``text`` (no header, no rule), as cells."""
    lines = text.splitlines()
    out = []
    for i, line in enumerate(lines):
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        is_rule = set(line) <= set("|-: ")
        is_head = i + 1 < len(lines) and lines[i + 1].startswith("| -")
        if line.startswith("| ") and not is_rule and not is_head:
            out.append(cells)
    return out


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
    assert "careful: 50/50 reached (thesis 36/50): NOT reproduced" in text
    # 50 attempts of one run are not independent trials: counts side by side, no p-value.
    assert "unit: attempts of one run" in text and "p =" not in text
    assert "steady: 50/50 reached (thesis 50/50): as in the thesis\n" in text
    row = next(r for r in _table_rows(text) if r[:2] == ["haic eps=0.05", "traj-1"])
    assert row[2] == "10/10 100 % [72, 100]"  # in the table ...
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
        {"controller": c, "disturbance": "push", "level": "medium", "reached": ok, "run": 0,
         "t_reached": 1.0 if ok else None, "x_N": 0.0, "y_N": 0.0, "x_end": 0.1, "y_end": 0.0}
        for c, ok in (("plain", share == 1.0), ("other", True))
    ]  # fmt: skip
    text = report.robustness_table(rows, wall_s=1.0)
    short = "push (0%, best 100%)" if share == 0.0 else "none"
    assert f"plain below 95 % at medium where some controller succeeds: {short}" in text
    assert "other below 95 % at medium where some controller succeeds: none" in text
    assert text.endswith("suite wall time: 1.0 s")


def _suite_rows(cells: dict[tuple[str, str], int], runs: int = 20) -> list[dict]:
    """``runs`` runs per (controller, disturbance) at level medium, the first ``k`` reached."""
    return [
        {"controller": c, "disturbance": d, "level": "medium", "reached": i < k, "run": i,
         "t_reached": 10.0 + i if i < k else None, "x_N": 0.0, "y_N": 0.0,
         "x_end": 0.01 * (i + 1), "y_end": 0.0}
        for (c, d), k in cells.items() for i in range(runs)
    ]  # fmt: skip


def _success_rows(text: str) -> dict[str, list[str]]:
    """The success table's rows by their first cell (the first table of the text)."""
    first = text.split("robustness: median t_reached")[0]
    return {r[0]: r[1:] for r in _table_rows(first)}


def test_robustness_marks_the_best_bold_and_the_significantly_worse():
    rows = _suite_rows({("a", "push"): 20, ("b", "push"): 0, ("c", "push"): 17,
                        ("d", "push"): 20, ("a", "kidnap"): 20, ("b", "kidnap"): 20,
                        ("c", "kidnap"): 20, ("d", "kidnap"): 20})  # fmt: skip
    success = _success_rows(report.robustness_table(rows))
    # Paired by seed (McNemar): 0/20 against 20/20 is 20 discordant seeds, p = 2^-19, far
    # below 0.05 after Holm; 17/20 is 3 discordant seeds, p = 0.25, not marked.
    assert success["push medium"] == [
        "**100 % [84, 100]**",
        "0 % [0, 16] ↓",
        "85 % [64, 95]",
        "**100 % [84, 100]**",
    ]
    # Every controller alike: nothing is bold, nothing marked.
    assert success["kidnap medium"] == ["100 % [84, 100]"] * 4


def test_robustness_corrects_for_the_comparisons_in_a_row():
    """14/20 against 20/20 on the same seeds (6 discordant, all one way) alone is McNemar's
    p = 2^-5 = 0.031; as one of two such comparisons (Holm) it is not significant."""
    one = _success_rows(report.robustness_table(_suite_rows({("a", "x"): 20, ("b", "x"): 14})))
    assert one["x medium"] == ["**100 % [84, 100]**", "70 % [48, 85] ↓"]
    two = _suite_rows({("a", "x"): 20, ("b", "x"): 14, ("c", "x"): 14})
    assert _success_rows(report.robustness_table(two))["x medium"] == [
        "**100 % [84, 100]**",
        "70 % [48, 85]",
        "70 % [48, 85]",
    ]


def test_robustness_pairs_the_controllers_by_seed():
    """Success is compared seed by seed: each cell keeps who succeeded on which seed, and
    two controllers that fail equally often on different seeds are not told apart."""
    rows = _suite_rows({("a", "x"): 20, ("b", "x"): 14})
    same = report.robustness_matrix(rows)
    assert same[("b", "x", "medium")].by_run == {i: i < 14 for i in range(20)}
    # a fails seeds 0-5, b seeds 14-19: 12 discordant seeds, 6 each way, p = 1.
    a = [dict(r, reached=r["run"] >= 6) for r in rows if r["controller"] == "a"]
    b = [r for r in rows if r["controller"] == "b"]
    assert _success_rows(report.robustness_table(a + b))["x medium"] == [
        "70 % [48, 85]", "70 % [48, 85]",
    ]  # fmt: skip


def test_robustness_legend_says_what_the_marks_mean_and_when_none_can_appear():
    text = report.robustness_table(_suite_rows({("a", "x"): 20, ("b", "x"): 0}))
    assert "20 runs per cell" in text and "Holm-adjusted" in text and "p < 0.05" in text
    assert "no difference can be marked" not in text
    few = report.robustness_table(_suite_rows({("a", "x"): 3, ("b", "x"): 0}, runs=3))
    assert "3 runs per cell" in few
    assert "even 100 % against 0 % gives p = 0.25: no difference can be marked" in few
    assert _success_rows(few)["x medium"] == ["**100 % [44, 100]**", "0 % [0, 56]"]


def test_robustness_medians_carry_bootstrap_intervals():
    text = report.robustness_table(_suite_rows({("a", "x"): 20, ("b", "x"): 0}))
    times = text.split("robustness: median t_reached")[1].split("robustness: median final")[0]
    t = {r[0]: r[1:] for r in _table_rows(times)}
    lo, hi = stats.bootstrap_median([10.0 + i for i in range(20)])
    assert t["x medium"] == [f"19.5 [{lo:.1f}, {hi:.1f}]", "-"]  # b never reached: no time
    errors = {r[0]: r[1:] for r in _table_rows(text.split("robustness: median final")[1])}
    assert errors["x medium"][0].startswith("0.105 [")


def test_markdown_tables_are_aligned_and_escape_pipes():
    text = markdown_table(("name", "|y_N|"), [("a", "1"), ("longer name", "12.5 [1, 20]")])
    lines = text.splitlines()
    assert len({len(line) for line in lines}) == 1  # every column padded to one width
    assert lines[0] == "| name        |      \\|y_N\\| |"
    assert lines[1] == "| ----------- | -----------: |"
    assert lines[3] == "| longer name | 12.5 [1, 20] |"


@pytest.mark.parametrize(
    ("value", "ci", "text"),
    [
        (0.13, (0.121, 0.1425), "0.130 [0.121, 0.142]"),
        (7.9, (7.7, 8.0), "7.90 [7.70, 8.00]"),
        (101.2, (48.0, 130.4), "101 [48, 130]"),
        (2.31e-6, (1.85e-6, 4.1e-6), "2.31e-06 [1.85e-06, 4.10e-06]"),
        (0.5, None, "0.500"),
        (None, None, "-"),
        (113.0, (112.96, 113.02), "113.00 [112.96, 113.02]"),  # bounds that differ read apart
        (1.0, (0.99999, 1.00001), "1.00000 [0.99999, 1.00001]"),
        (1.0, (0.9999999, 1.0000001), "1.00000 [1.00000, 1.00000]"),  # three more digits at most
        (2.0, (2.0, 2.0), "2.00 [2.00, 2.00]"),  # equal values: a deterministic outcome
    ],
)
def test_a_median_and_its_interval_share_one_format(value, ci, text):
    assert median_cell(value, ci) == text


def test_rate_cells_give_the_wilson_interval_in_percent():
    assert rate_cell(20, 20) == "100 % [84, 100]"
    assert rate_cell(3, 3, counts=True) == "3/3 100 % [44, 100]"
    assert rate_cell(1, 2, ci=(0.25, 0.75)) == "50 % [25, 75]"  # summary.json's interval
    assert rate_cell(0, 0) == "-"


def test_the_summary_table_shows_summary_json_intervals_once_complete():
    base = {"attempts": 20, "reached": 20, "converged": 19, "settled": 0, "settle_assessed": 0,
            "t_conv_median": 12.0, "t_conv_max": 20.0, "J_median": 40.0, "c_N_median": 1e-6,
            "abs_y_N_median": 0.0125, "statuses": {"ok": 20}}  # fmt: skip
    ci = {"reached_ci95": [0.84, 1.0], "converged_ci95": [0.76, 0.99],
          "t_conv_median_ci95": [11.0, 13.0], "J_median_ci95": [38.0, 45.5],
          "c_N_median_ci95": [8e-7, 2e-6], "abs_y_N_median_ci95": [0.01, 0.015]}  # fmt: skip
    done = report.table({"scenario": "s", "variants": {"v": {**base, **ci}}})
    assert _table_rows(done)[0] == [
        "v", "20/20 100 % [84, 100]", "19/20 95 % [76, 99]", "-", "12.0 [11.0, 13.0]", "20",
        "40.0 [38.0, 45.5]", "1.00e-06 [8.00e-07, 2.00e-06]", "0.0125 [0.0100, 0.0150]", "ok:20",
    ]  # fmt: skip
    assert "95 % interval" in done
    running = report.table({"scenario": "s", "variants": {"v": base}})
    assert _table_rows(running)[0][1:3] == ["20/20 100 % [84, 100]", "19/20 95 % [76, 99]"]
    assert _table_rows(running)[0][4] == "12.0"  # no bootstrap before the run is complete
    assert "no intervals yet" in running


def test_variants_of_a_scenario_wide_grid_are_rebuilt_from_the_summary():
    """arena_deadband's grid varies plant.wheel_frictionloss, which `resolved` also lists
    in its plant section: the report must still get every variant back."""
    import json

    from haic_mj.report.data import scenario_variants
    from haic_mj.scenario import load_scenario
    from tests.conftest import REPO

    sc = load_scenario(REPO / "scenarios" / "arena_deadband.yaml")
    summary = json.loads(json.dumps({"resolved": sc.resolved()}))  # as summary.json has it
    variants = scenario_variants(summary)
    assert list(variants) == [v.name for v in sc.variants] and len(variants) > 1


def _primary(text: str) -> dict[str, list[str]]:
    """The pooled table of the primary comparison, by quantity."""
    part = text.split("primary comparison (declared")[1].split("pooled: success")[0]
    return {r[0]: r[1:] for r in _table_rows(part)}


def _per_cell(text: str, which: str) -> dict[str, list[str]]:
    part = text.split(f"primary comparison per cell: {which}")[1].split("\n\n")[1]
    return {r[0]: r[1:] for r in _table_rows(part)}


def test_the_primary_comparison_gives_paired_effect_sizes_pooled_over_seeds():
    """a succeeds on 6 more seeds of cell x (20 against 14) and alike in y; J is lower by 1
    on every seed. The unit is the seed, and each table names its test and its n."""
    rows = _suite_rows({("a", "x"): 20, ("b", "x"): 14, ("a", "y"): 10, ("b", "y"): 10})
    for r in rows:
        r["J"] = r["run"] + (1.0 if r["controller"] == "a" else 2.0)
    text = report.robustness_table(rows, primary=["a", "b"])
    pooled = _primary(text)
    # 6 of the 40 (seed, cell) pairs differ, all for a: +15 pp; and the six seeds that carry
    # it are resampled whole, so the interval excludes 0 (Wilcoxon on 20 seed means too).
    assert pooled["success rate [pp]"][1:3] == ["20", "40"]  # seeds, (seed, cell) pairs
    assert pooled["success rate [pp]"][0].startswith("+15.0 [+")
    assert float(pooled["success rate [pp]"][3]) < 0.05
    # Every pair ties: no interval to resample, said so rather than "[0, 0]".
    assert pooled["final \\|xy\\| error [m]"][0] == "0 (all 40 pairs alike)"
    assert pooled["t_reached [s]"][:3] == ["0 (all 24 pairs alike)", "14", "24"]
    assert pooled["J"][0] == "-1.00 (all 40 pairs alike)"
    success = _per_cell(text, "success")
    assert success["x medium"][:5] == ["20", "100 % [84, 100]", "70 % [48, 85]",
                                       success["x medium"][3], "discordant 6 vs 0"]  # fmt: skip
    assert success["x medium"][5:] == ["0.031", "0.062"]  # McNemar 2^-5, Holm over 2 cells
    assert success["y medium"][4:] == ["no discordant pairs", "1", "1"]
    for legend in ("Wilcoxon: signed-rank test", "n = seeds", "McNemar: exact", "Newcombe"):
        assert legend in text
    assert text.endswith("\n")  # the sections end on a blank line; no wall time given


def test_the_primary_comparison_names_what_it_cannot_estimate():
    """One seed has no bootstrap interval; a controller that never succeeds has no time."""
    one = report.robustness_table(_suite_rows({("a", "x"): 1, ("b", "x"): 0}, runs=1),
                                  primary=["a", "b"])  # fmt: skip
    assert _primary(one)["success rate [pp]"][0] == "+100 (1 seed: no interval)"
    assert _primary(one)["t_reached [s]"][:3] == ["-", "0", "0"]
    assert _per_cell(one, "median paired difference")["x medium"][1] == "- (n 0)"
    # The per-cell rate difference keeps Newcombe's interval: one seed is not certainty.
    assert _per_cell(one, "success")["x medium"][3].startswith("+100 [")
    without = report.robustness_table(_suite_rows({("a", "x"): 20, ("b", "x"): 0}))
    assert "primary comparison (declared" not in without  # none declared: no headline
    assert "| J " not in one  # runs.csv without J: no J row


def test_the_aggregates_give_p_of_improvement_and_the_performance_profile():
    rows = _suite_rows({("a", "x"): 20, ("b", "x"): 0, ("c", "x"): 10,
                        ("a", "y"): 20, ("b", "y"): 0, ("c", "y"): 20})  # fmt: skip
    text = report.robustness_table(rows)
    part = text.split("aggregate over the 2 cells every controller ran")[1]
    poi = {r[0]: r[1:] for r in _table_rows(part.split("per cell the Mann-Whitney")[0])}
    # a always succeeds, b never: P(a > b) = 1 on every resample; c's cells 10/20 and 20/20.
    assert poi["a"] == ["-", "1.00 [1.00, 1.00]", poi["a"][2]]
    assert poi["b"][:2] == ["0.00 [0.00, 0.00]", "-"]
    assert poi["a"][2].startswith("0.62 [") and poi["c"][0].startswith("0.38 [")  # 1 - P
    profile = {r[0]: r[1:] for r in _table_rows(part.split("at least τ")[1])}
    assert profile["b"] == ["0.00 [0.00, 0.00]"] * 5  # never succeeds
    assert profile["c"][0] == "1.00 [0.50, 1.00]" and profile["c"][-1].startswith("0.50 [")
    assert "n = cells" in text and "StratifiedIndependentBootstrap" in text


def test_the_aggregates_figure_draws_the_profile_and_the_primary_forest(tmp_path):
    rows = _suite_rows({("a", "x"): 20, ("b", "x"): 14})
    (png,) = _aggregates_figure(rows, ["a", "b"], tmp_path)
    assert png.name == "aggregates.png" and png.stat().st_size > 10_000
    assert _aggregates_figure(_suite_rows({("a", "x"): 3}), None, tmp_path) == []
