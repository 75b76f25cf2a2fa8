"""The thesis' chapter-5 findings beside ours: the arena table and where it does not reproduce.

Kept apart from the generic tables because it holds the thesis' own numbers
(:data:`THESIS_ARENA_REACHED`) and compares HAIC variants by their parameters: ε
(``params.eps``) and Algorithm 2 or 3 (``params.reset_on_goal``), read from each
variant's resolved parameters and never from its name. A variant whose controller has no
ε is not compared.
"""

from __future__ import annotations

from typing import Any

from haic_mj.report.cells import INTERVAL_LEGEND, markdown_table, median_cell, median_of, rate_cell
from haic_mj.report.data import by_variant
from haic_mj.stats import fisher_exact

__all__ = ["THESIS_ARENA_REACHED", "arena_table"]


def _verdict(ours: int, theirs: int, n: int, p: float) -> str:
    """Whether our count of reached goals tells the thesis' story: all reached, or some
    missed, and for the latter whether the counts themselves differ (Fisher, p < 0.05)."""
    if ours == n and theirs == n:
        return "as in the thesis"
    if ours == n:
        return (
            "NOT reproduced: the model's drivetrain deadband is weaker than Cody's; see "
            "scenarios/arena_deadband.yaml, thesis_calibration.yaml and README 'Chapter 5'"
        )
    if theirs == n:
        return "NOT reproduced: goals missed where the thesis reached all"
    if p < 0.05:
        return "goals missed as in the thesis, but significantly more or fewer"
    return "goals missed as in the thesis, in a count the test cannot tell apart"


#: Thesis 5-2 (Figures 5-5, 5-7): goals reached of 50, per ε, on the real Cody.
THESIS_ARENA_REACHED = {0.05: 50, 0.005: 30}

#: Goal attempts of the thesis' arena experiment (10 laps of 5 goals).
THESIS_ARENA_ATTEMPTS = 50


def arena_table(rows: list[dict], variants: dict[str, Any] | None = None) -> str:
    """Per variant and trajectory (goal): goals reached, median |x_N|, |y_N|, |θ_N| (5-2).

    The text form of the box plots of Figures 5-5 and 5-7, every rate and median with
    its 95 % interval, followed by the thesis' finding beside ours (``variants``: the
    scenario's variants by name, for their parameters; without them the comparison
    lists no variant).
    """
    head = ("variant", "trajectory", "reached", "|x_N| median [m]", "|y_N| median [m]",
            "|theta_N| median [rad]")  # fmt: skip
    table = []
    for name, rs in by_variant(rows).items():
        for goal in sorted({r["goal"] for r in rs}):
            g = [r for r in rs if r["goal"] == goal]
            reached = sum(bool(r["reached"]) for r in g)
            medians = [median_cell(*median_of([abs(r[k]) for r in g]), ".3f")
                       for k in ("x_N", "y_N", "theta_N")]  # fmt: skip
            table.append((name, f"traj-{goal}", rate_cell(reached, len(g), counts=True), *medians))
    return "\n".join([
        "per trajectory (traj-i ends at goal z_i):", "", markdown_table(head, table, left=2), "",
        INTERVAL_LEGEND, "", _arena_against_thesis(rows, variants or {}),
    ])  # fmt: skip


def _arena_against_thesis(rows: list[dict], variants: dict[str, Any]) -> str:
    """The thesis' finding beside ours, saying plainly where it does not reproduce.

    Only variants with a thesis ε and the thesis' 50 attempts are compared. The thesis
    ran Algorithm 2 only on the robot; Algorithm 3 variants are named and left out.
    """
    lines = ["against the thesis (5-2: eps=0.05 reached 50/50; eps=0.005 30/50, traj-3 and "
             "traj-4 failed):"]  # fmt: skip
    for name, rs in by_variant(rows).items():
        params = getattr(variants.get(name), "params", None)
        eps = getattr(params, "eps", None)
        theirs = THESIS_ARENA_REACHED.get(float(eps)) if eps is not None else None
        if theirs is None or len(rs) != THESIS_ARENA_ATTEMPTS:
            continue
        if getattr(params, "reset_on_goal", False):
            lines.append(f"  {name}: Algorithm 3 was not run on the robot in the thesis")
            continue
        ours, n = sum(bool(r["reached"]) for r in rs), THESIS_ARENA_ATTEMPTS
        p = fisher_exact(ours, n - ours, theirs, n - theirs)
        verdict = _verdict(ours, theirs, n, p)
        test = f"Fisher's exact test of ours against the thesis', two-sided: p = {p:.2g}"
        lines.append(f"  {name}: {ours}/{n} reached (thesis {theirs}/{n}): {verdict} ({test})")
    if len(lines) == 1:
        lines.append(f"  (no variant with the thesis' ε and its {THESIS_ARENA_ATTEMPTS} attempts)")
    return "\n".join(lines)
