"""The frontier search on synthetic responses that bisection alone gets wrong: one that is
not monotone (success comes back beyond a failure), one whose frontier is the run length,
and bracket ends whose few seeds cannot tell the level apart (topped up)."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from haic_mj.frontier.search import (
    LONGER,
    MIN_SCAN,
    SEED_CAP,
    Axis,
    brackets,
    next_round,
    scan_grid,
    time_limited,
    top_up,
)
from haic_mj.stats import wilson

LEVELS = [0.95, 0.5]
#: Seed ``i`` at magnitude ``m`` succeeds or not.
Response = Callable[[float, int], bool]


def run_search(axis: Axis, ok: Response, seeds: int = 8, cap: int = SEED_CAP):
    """The search to its end: each round's requests run their seeds n .. n + k - 1."""
    counts: dict[float, tuple[int, int]] = {}
    rounds: list[dict[float, int]] = []
    for _ in range(100):
        todo = next_round(axis, counts, LEVELS, seeds, cap)
        if not todo:
            return counts, rounds
        rounds.append(todo)
        for m, k in todo.items():
            s, n = counts.get(m, (0, 0))
            counts[m] = (s + sum(ok(m, i) for i in range(n, n + k)), n + k)
    raise AssertionError("the search did not end")


def rate_response(rate_at: Callable[[float], float]) -> Response:
    """Seeds spread evenly at the rate: of seeds 0..n-1, floor(n * rate) succeed."""
    return lambda m, i: int((i + 1) * rate_at(m) + 1e-9) > int(i * rate_at(m) + 1e-9)


def kidnap(m: float) -> float:
    """The issue's kidnap response of HAIC Alg. 2: 8/8 to 0.45 m, 4/8 at 0.6, 1/8 at 0.75,
    then 8/8 again at 1.0 and 1.5 m (the robot lands where it recovers)."""
    return 1.0 if m < 0.55 else 0.5 if m < 0.7 else 0.125 if m < 0.9 else 1.0


def test_scan_grid_spans_the_range_mild_end_first():
    assert scan_grid(Axis(0.0, 1.5, scan=7)) == [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5]
    assert scan_grid(Axis(0.0, 1.5)) == [0.0, 1.5]  # scan 2: the two ends, as before
    assert scan_grid(Axis(0.0, 3.0, integer=True, scan=8)) == [0.0, 1.0, 2.0, 3.0]
    assert scan_grid(Axis(0.2, 1.0, worse="decreasing", scan=MIN_SCAN))[:2] == [1.0, 0.84]
    assert len(scan_grid(Axis(1e-4, 1.0, log=True, scan=MIN_SCAN))) == MIN_SCAN
    # A probe budget below the scan ends the search where the budget does.
    small = Axis(0.0, 1.0, scan=MIN_SCAN, max_probes=4)
    assert next_round(small, {}, LEVELS, 8) == {0.0: 8, 0.2: 8, 0.4: 8, 0.6: 8}
    assert next_round(small, {0.0: (8, 8), 0.2: (8, 8), 0.4: (0, 8), 0.6: (0, 8)}, LEVELS, 8) == {}


def test_non_monotone_response_finds_the_first_failure_and_is_flagged():
    # The ends alone (today's search) see 8/8 at 0 and at 1.5 m: "beyond range".
    ends, _ = run_search(Axis(0.0, 1.5, tolerance=0.02, max_probes=16), rate_response(kidnap))
    assert sorted(ends) == [0.0, 1.5]
    # The scan sees the failures inside and bisects to the first one from the mild end.
    axis = Axis(0.0, 1.5, tolerance=0.02, max_probes=16, scan=7)
    counts, rounds = run_search(axis, rate_response(kidnap))
    assert list(rounds[0]) == scan_grid(axis)  # the whole scan first, in one round
    b95, b50 = brackets(axis, counts, LEVELS)
    assert b95.status == b50.status == "found"
    assert b95.m_pass < 0.55 <= b95.m_fail and b95.m_fail - b95.m_pass <= 1.5 * 0.02
    assert b50.m_pass < 0.7 <= b50.m_fail
    assert b95.non_monotone and b50.non_monotone  # 8/8 again at 1.0 and beyond
    monotone, _ = run_search(axis, rate_response(lambda m: 1.0 if m < 0.55 else 0.0))
    assert not any(b.non_monotone for b in brackets(axis, monotone, LEVELS))


def test_a_failing_mild_end_with_a_pass_beyond_is_non_monotone():
    axis = Axis(0.0, 10.0, scan=MIN_SCAN)
    counts = {0.0: (0, 8), 2.0: (8, 8), 4.0: (0, 8), 6.0: (0, 8), 8.0: (0, 8), 10.0: (0, 8)}
    (b,) = brackets(axis, counts, [0.5])
    assert (b.status, b.m_fail, b.non_monotone) == ("below", 0.0, True)


def test_top_up_doubles_the_seeds_of_an_undecided_end_up_to_the_cap():
    axis = Axis(0.0, 1.0, tolerance=0.6)  # the bracket [0.5, 1.0] is found at once
    counts = {0.0: (8, 8), 0.5: (8, 8), 1.0: (0, 8)}
    # 8/8 is [68 %, 100 %]: it cannot tell 95 % apart; 0/8 is [0, 32 %]: it can.
    assert top_up(axis, counts, [0.95]) == {0.5: 8}
    assert top_up(axis, {**counts, 0.5: (16, 16)}, [0.95]) == {0.5: 16}
    assert top_up(axis, {**counts, 0.5: (32, 32)}, [0.95]) == {}  # at the cap
    assert top_up(axis, counts, [0.95], cap=12) == {0.5: 4}
    # An open level's ends are topped up before it is bisected further.
    assert top_up(Axis(0.0, 1.0), counts, [0.95]) == {0.5: 8}
    assert next_round(Axis(0.0, 1.0), counts, [0.95], 8) == {0.5: 8}
    assert next_round(Axis(0.0, 1.0), {**counts, 0.5: (32, 32)}, [0.95], 8) == {0.75: 8}


def test_top_up_that_reveals_a_failure_moves_the_bracket_milder():
    """Between 0.3 and 0.6 success is 80 %: the first 8 seeds all pass, more show it."""

    def ok(m: float, i: int) -> bool:
        if m < 0.3:
            return True
        return m < 0.6 and (i < 8 or i % 3 != 0)

    axis = Axis(0.0, 1.0, tolerance=0.02, max_probes=16, scan=MIN_SCAN)
    counts, _ = run_search(axis, ok)
    b95 = brackets(axis, counts, [0.95])[0]
    assert b95.status == "found" and b95.m_pass < 0.3 <= b95.m_fail, b95
    assert not b95.non_monotone  # 8/8 at 0.5 is a bisection point's, not the scan's
    assert any(m >= 0.3 and n > 8 for m, (_, n) in counts.items())  # a top-up showed it
    assert all(n <= SEED_CAP for _, n in counts.values())
    for b in brackets(axis, counts, LEVELS):  # every end decided, or at the cap
        for m in (b.m_pass, b.m_fail):
            if m is not None:
                lo, hi = wilson(*counts[m]) or (0.0, 1.0)
                assert not lo <= b.level <= hi or counts[m][1] == SEED_CAP, (b, counts[m])


def recovery(run_s: float) -> Response:
    """A kidnap of m metres at 30 s takes 50 m seconds to recover from: a run of 60 s
    passes up to 0.6 m, one of 90 s up to 1.2 m (the controller's own limit: 1.3 m)."""
    return lambda m, i: m < 1.3 and 30.0 + 50.0 * m <= run_s


@pytest.mark.parametrize(("response", "limited"), [(recovery, True), (None, False)])
def test_time_limit_check_flags_a_response_that_needs_more_time(response, limited):
    def fixed(run_s: float) -> Response:  # a limit that does not move with the run length
        return lambda m, i: m < 0.6

    make = response or fixed
    axis = Axis(0.0, 1.5, tolerance=0.02, max_probes=16, scan=MIN_SCAN)
    counts, _ = run_search(axis, make(60.0))
    for b in brackets(axis, counts, LEVELS):
        assert b.status == "found" and b.m_pass <= 0.6 <= b.m_fail
        ends = [m for m in (b.m_pass, b.m_fail) if m is not None]
        longer = {m: (sum(make(60.0 * LONGER)(m, i) for i in range(counts[m][1])),
                      counts[m][1]) for m in ends}  # fmt: skip
        flagged = time_limited(b, counts, longer)
        assert bool(flagged) is limited
        if limited:
            assert flagged == [b.m_fail]  # the first failure passes with 90 s
    assert time_limited(brackets(axis, counts, [0.5])[0], counts, {}) == []  # not re-run
