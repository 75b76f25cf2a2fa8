"""The frontier's run lengths, seed top-ups and time-limit check, end to end: a class that
fires at a drawn time runs ``settle`` seconds past its latest firing, each bracket end is
run again 1.5 x longer, bracket ends get seeds until their Wilson interval excludes the
level or the cap; frontier.csv and the table say which. The search's orchestration
(:func:`plan_step`, the rounds, the counts) on synthetic responses, one real unicycle
search, and bad keys refused in one located line."""

from __future__ import annotations

import pytest

from haic_mj.frontier.run import (
    State,
    _count,
    axes,
    block_seed,
    job_name,
    plan_step,
    round_raw,
    rounds_of,
)
from haic_mj.frontier.tables import frontier_rows, read_frontier_csv
from haic_mj.report.tables import frontier_markdown
from haic_mj.scenario import from_mapping, load_scenario
from haic_mj.scenario.frontier import run_length
from haic_mj.stats import wilson
from tests.conftest import run_cli
from tests.test_scenario_errors import OK, assert_one_line_exit_2

#: A kidnap at a drawn 5-8 s that settles for 4 s (runs of 12 s, checked with 14 s), and a
#: latency that acts for the whole run (the scenario's 60 s, checked with 90 s).
SCENARIO = """
description: frontier run lengths
plant: {type: unicycle}
controllers:
  - type: polar
starts: {type: poses, poses: [[0.5, 0.5, 0.5]]}
goals: [[0, 0, 0]]
stop: {rule: duration, timeout: 60, x_tol: 0.05, theta_tol: 0.2, v_tol: 0.05,
       omega_tol: 0.2, hold: 0.5}
record: {enabled: false}
frontier:
  seeds_per_probe: 2
  max_seeds: 8
  max_probes: 8
  scan: 6
  tolerance: 0.1
  settle: 4
  classes:
    kidnap:
      disturbance: {type: kidnap, at: {uniform: [5, 8]}, offset: ["-$m", 0, 0]}
      range: [0, 4]
    latency:
      disturbance: {type: sensor, latency: $m}
      range: [0, 20]
      integer: true
"""


def _response(cls: str, m: float, seed: int, run_s: float) -> bool:
    """Synthetic: a kidnap of m metres at 8 s takes 2 m seconds to recover from, and the
    controller cannot recover beyond 2.9 m (a run of 12 s passes to 2 m, one of 14 s to
    2.9 m: time-limited); latency fails beyond 11 periods however long the run."""
    if cls == "kidnap":
        return m < 2.9 and 8.0 + 2.0 * m <= run_s
    return m <= 11


def _drive(sc, ok=_response) -> tuple[State, list]:
    """The search to its end with ``ok`` in place of the simulation; every round's scenario
    is built and resolved, as the search runs it."""
    fr = sc.model.frontier
    state, rounds = State(), []
    for _ in range(100):
        jobs = plan_step(sc, state)
        if not jobs:
            return state, rounds
        for group in rounds_of(jobs):
            rsc = from_mapping(round_raw(sc, group, len(rounds)), sc.path)
            rounds.append((group, rsc))
            rows = []
            for j in group:
                run_s = run_length(fr, j.cls, sc.model.stop.timeout)[j.longer]
                rows += [{"variant": job_name(sc, j), "disturbance": j.cls, "magnitude": j.m,
                          "longer": j.longer, "reached": ok(j.cls, j.m, i, run_s)}
                         for i in range(j.first, j.first + j.count)]  # fmt: skip
            _count(state, group, rows)
    raise AssertionError("the search did not end")


def test_settle_sets_each_class_run_length_and_the_longer_check(write_scenario):
    sc = load_scenario(write_scenario(SCENARIO))
    fr = sc.model.frontier
    assert run_length(fr, "kidnap", 60) == (12.0, 14.0)  # latest firing 8 s + 4 s, + 6 s
    assert run_length(fr, "latency", 60) == (60.0, 90.0)  # acts throughout: stop.timeout
    own = load_scenario(
        write_scenario(SCENARIO.replace("range: [0, 4]", "range: [0, 4]\n      settle: 10"))
    )
    assert run_length(own.model.frontier, "kidnap", 60) == (18.0, 23.0)  # its own settle
    _, rounds = _drive(sc)
    for group, rsc in rounds:  # each round's variants run exactly their class's length
        by_name = {v.name: v for v in rsc.variants}
        assert sorted(by_name) == sorted(job_name(sc, j) for j in group)
        for j in group:
            want = run_length(fr, j.cls, 60)[j.longer]
            assert by_name[job_name(sc, j)].stop.timeout == want
            assert rsc.model.repeats == j.count
            assert rsc.model.seed == block_seed(sc.model.seed, j.first)


def test_time_limit_check_flags_the_class_that_needs_more_time(write_scenario):
    sc = load_scenario(write_scenario(SCENARIO))
    state, rounds = _drive(sc)
    table = frontier_rows(sc, axes(sc), state.counts, state.longer)
    kid = [r for r in table if r["class"] == "kidnap"]
    assert all(r["time_limited"] for r in kid), kid
    for r in kid:  # the bracket holds the 12 s run's limit (2 m); 14 s passes beyond it
        assert r["m_pass"] <= 2.0 < r["m_fail"] and r["fail_longer_rate"] == 1.0
        assert r["timeout"] == 12.0 and r["longer_timeout"] == 14.0
    lat = [r for r in table if r["class"] == "latency"]
    assert lat and not any(r["time_limited"] for r in lat)
    assert all(r["m_pass"] <= 11 < r["m_fail"] for r in lat)
    # the longer runs are every block of seeds the bracket ends ran, no more
    for key, per in state.longer.items():
        ends = {m for r in table if (r["controller"], r["class"]) == key
                for m in (r["m_pass"], r["m_fail"]) if m is not None}  # fmt: skip
        assert set(per) == ends and all(per[m][1] == state.counts[key][m][1] for m in ends)
    assert "(time-limited)" in frontier_markdown(table)
    # the check runs once a (variant, class) search is over: no round mixes a class's
    # probes and its check
    for group, _ in rounds:
        assert len({j.longer for j in group if j.cls == "kidnap"}) <= 1


def test_top_up_stops_at_wilson_exclusion_or_at_the_cap(write_scenario):
    sc = load_scenario(write_scenario(SCENARIO))
    state, rounds = _drive(sc)
    table = frontier_rows(sc, axes(sc), state.counts, state.longer)
    for r in table:
        for end in ("pass", "fail"):
            if r[f"m_{end}"] is None:
                continue
            s, n = r[f"{end}_successes"], r[f"{end}_trials"]
            lo, hi = wilson(s, n)
            if r[f"{end}_seeds"] == "excluded":
                assert not lo <= r["level"] <= hi and n <= 8
            else:
                assert r[f"{end}_seeds"] == "cap" and n == 8 and lo <= r["level"] <= hi
    lat95 = next(r for r in table if r["class"] == "latency" and r["level"] == 0.95)
    # 8/8 cannot tell 95 % apart (Wilson [68, 100] %): the cap; 0/2 already excludes it
    assert (lat95["pass_trials"], lat95["pass_seeds"]) == (8, "cap")
    assert (lat95["fail_trials"], lat95["fail_seeds"]) == (4, "excluded")  # 0/4 for 50 %
    # seeds 0.. of a probe, in blocks 2, 2, 4: each block its own round and seed
    blocks = state.blocks[("polar", "latency", lat95["m_pass"])]
    assert blocks == [(0, 2), (2, 2), (4, 4)]
    seeds = {rsc.model.seed for group, rsc in rounds}
    assert {block_seed(0, 0), block_seed(0, 2), block_seed(0, 4)} <= seeds
    assert block_seed(0, 0) == 0 and len({block_seed(0, f) for f in (2, 4, 8)}) == 3


def test_a_real_search_writes_run_lengths_top_ups_and_the_check(write_scenario, tmp_path):
    """On the unicycle: every row's ``steps`` is its run length, the longer rows are the
    bracket ends' seeds again, and frontier.csv says why each end's seeds stopped."""
    from haic_mj.record import read_runs

    text = (SCENARIO.replace("seeds_per_probe: 2", "seeds_per_probe: 1")
            .replace("max_seeds: 8", "max_seeds: 2").replace("max_probes: 8", "max_probes: 2")
            .replace("scan: 6", "scan: 2").replace("timeout: 60", "timeout: 15")
            .split("    latency:")[0])  # fmt: skip
    out = tmp_path / "out"
    proc = run_cli("run", str(write_scenario(text)), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    rows = read_runs(out)
    assert {(r["timeout"], r["longer"]) for r in rows} == {(12.0, False), (14.0, True)}
    assert all(r["steps"] == round(10 * r["timeout"]) for r in rows)
    table = read_frontier_csv(out / "frontier.csv")
    for t in table:
        for end in ("pass", "fail"):
            m = t[f"m_{end}"]
            if m is None:
                continue
            mine = [r for r in rows if r["magnitude"] == m]
            short = sorted(r["run"] for r in mine if not r["longer"])
            assert short == list(range(int(t[f"{end}_trials"])))  # seeds 0..n-1, once each
            assert sorted(r["run"] for r in mine if r["longer"]) == short
            assert t[f"{end}_seeds"] in ("excluded", "cap")
        assert isinstance(t["time_limited"], bool)


# ------------------------------------------------------------------------ bad input

FRONTIER = (
    "frontier:\n  classes:\n    kid:\n"
    "      disturbance: {type: kidnap, at: 1, offset: [$m, 0, 0]}\n      range: [0, 1]\n"
)
LAT = "    lat:\n      disturbance: {type: sensor, latency: $m}\n      range: [0, 3]\n"

BAD = {
    "settle_negative": (
        FRONTIER.replace("frontier:\n", "frontier:\n  settle: -1\n"),
        ":7: frontier.settle:",
        "greater than 0",
    ),
    "settle_too_long": (
        FRONTIER.replace("frontier:\n", "frontier:\n  settle: 50000\n"),
        ":7: frontier.settle:",
        "less than or equal to 10000",
    ),
    "settle_text": (
        FRONTIER.replace("frontier:\n", "frontier:\n  settle: long\n"),
        ":7: frontier.settle:",
        "(got 'long')",
    ),
    "class_settle_without_at": (
        FRONTIER + LAT + "      settle: 5\n",
        ":11: frontier.classes.lat:",
        "settle: needs a disturbance that fires at a time",
    ),
    "class_settle_past_the_longest_run": (
        FRONTIER.replace("at: 1,", "at: 90000,") + "      settle: 9000\n",
        ":11: frontier.classes.kid.settle:",
        "exceed 100000 s",
    ),
    "max_seeds_below_seeds": (
        FRONTIER.replace("frontier:\n", "frontier:\n  seeds_per_probe: 8\n  max_seeds: 4\n"),
        ":6: frontier:",
        "max_seeds (4) must not be below seeds_per_probe (8)",
    ),
    "max_seeds_zero": (
        FRONTIER.replace("frontier:\n", "frontier:\n  max_seeds: 0\n"),
        ":7: frontier.max_seeds:",
        "greater than or equal to 1",
    ),
    "bad_distribution_in_template": (
        FRONTIER.replace("at: 1,", "at: {uniform: [3, 1]},"),
        ":9: frontier.classes.kid.disturbance: at $m = 0.0: uniform: [low, high]",
        "low <= high",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_frontier_key_is_one_located_line(case, tmp_path):
    text, where, what = BAD[case]
    assert_one_line_exit_2(tmp_path, case, OK + text, where, what)


def test_a_round_variant_names_its_searched_variant():
    """Rows are matched to their controller by name, with or without the run length."""
    from haic_mj.frontier.tables import searched_variant

    assert searched_variant("haic alg2 timeout=120 kidnap:0.4") == "haic alg2"
    assert searched_variant("haic alg2 kidnap:0.4") == "haic alg2"  # a pre-settle directory
    assert searched_variant("polar timeout=90 latency:3") == "polar"
