"""The thesis' chapter-5 findings beside ours: the arena table, compared per trajectory.

Kept apart from the generic tables because it holds the thesis' own numbers
(:data:`THESIS_ARENA_PER_TRAJECTORY`) and compares HAIC variants by their parameters: ε
(``params.eps``) and Algorithm 2 or 3 (``params.reset_on_goal``), read from each
variant's resolved parameters and never from its name. A variant whose controller has no
ε is not compared.

The thesis counts, and so does this comparison, *attempts of one run*: the robot drives
10 laps of the five goals in one continuous run, so a trajectory's 10 attempts follow one
another, each starting where the last lap ended and with the beliefs it left. They are
not independent trials, so no test that treats them as such (Fisher's, say) is reported:
the comparison gives the counts side by side, trajectory by trajectory, and says where
the thesis' finding (all reached, or some missed) does not reproduce.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from haic_mj.report.cells import INTERVAL_LEGEND, markdown_table, median_cell, median_of, rate_cell
from haic_mj.report.data import by_variant, param

#: Thesis 5-2, goals reached of 10 laps on the real Cody, traj-1 .. traj-5, per ε.
#: ε = 0.05: all 50 (Fig. 5-5). ε = 0.005 (Fig. 5-7): traj-3 1 of 10 (θ settles in one
#: sample only, Fig. 5-9), traj-4 5 of 10 (x converges in five, Fig. 5-10), the other three
#: 10 of 10 (Fig. 5-8 plots those 30 samples only: 36 of 50 in all, not 30).
THESIS_ARENA_PER_TRAJECTORY = {0.05: (10, 10, 10, 10, 10), 0.005: (10, 10, 1, 5, 10)}

#: Laps of the thesis' arena experiment: each trajectory's attempts.
THESIS_ARENA_LAPS = 10

#: Goal attempts of the thesis' arena experiment (10 laps of 5 goals).
THESIS_ARENA_ATTEMPTS = 50

#: Goals reached of 50, per ε: the per-trajectory counts added up (50 and 36).
THESIS_ARENA_REACHED = {eps: sum(c) for eps, c in THESIS_ARENA_PER_TRAJECTORY.items()}

#: The unit of both sides' counts and why no p-value comes with them.
UNIT = (
    "unit: attempts of one run (10 laps of one continuous run reach each goal once per "
    "lap, each lap starting where the last ended), so a trajectory's 10 attempts are not "
    "independent trials: no p-value is given, and the intervals above describe the laps "
    "only"
)


@dataclass(frozen=True)
class TrajectoryCount:
    """One trajectory's goals reached, ours and the thesis', of the same number of laps."""

    trajectory: int
    ours: int
    theirs: int
    laps: int

    @property
    def reproduced(self) -> bool:
        """The thesis' finding holds: all reached in both, or some missed in both."""
        return (self.ours == self.laps) == (self.theirs == self.laps)

    @property
    def verdict(self) -> str:
        """Our count against the thesis' in words (a count alone: the attempts are not
        independent trials, see :data:`UNIT`)."""
        n, ours, theirs = self.laps, self.ours, self.theirs
        if ours == theirs:
            return "as in the thesis"
        if ours == n:
            return f"all reached where the thesis missed {n - theirs}"
        if theirs == n:
            return f"{n - ours} missed where the thesis reached all"
        return f"{ours} against {theirs} reached"


def per_trajectory(rows: list[dict], eps: float) -> list[TrajectoryCount] | None:
    """One variant's goals reached per trajectory beside the thesis' at ``eps``.

    None where the thesis has no count for ``eps``, or the rows are not the thesis'
    design (:data:`THESIS_ARENA_LAPS` attempts of each of the five goals).
    """
    theirs = THESIS_ARENA_PER_TRAJECTORY.get(float(eps))
    goals = [[r for r in rows if r["goal"] == g] for g in range(1, 6)]
    if theirs is None or any(len(g) != THESIS_ARENA_LAPS for g in goals):
        return None
    return [TrajectoryCount(i + 1, sum(bool(r["reached"]) for r in g), theirs[i],
                            THESIS_ARENA_LAPS) for i, g in enumerate(goals)]  # fmt: skip


def arena_table(rows: list[dict], variants: dict[str, Any] | None = None) -> str:
    """Per variant and trajectory (goal): goals reached, median |x_N|, |y_N|, |θ_N| (5-2).

    The text form of the box plots of Figures 5-5 and 5-7, every rate and median with
    its 95 % interval, followed by the thesis' finding beside ours, per trajectory
    (``variants``: the scenario's variants by name, for their parameters; without them
    the comparison lists no variant).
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
    """The thesis' finding beside ours, per trajectory, saying plainly where it does not
    reproduce.

    Only variants with a thesis ε and the thesis' 10 laps of 5 goals are compared. The
    thesis ran Algorithm 2 only on the robot; Algorithm 3 variants are named and left out.
    """
    lines = ["against the thesis (5-2, Figs. 5-5 and 5-7 to 5-10: eps=0.05 reached 10/10 on "
             "every trajectory; eps=0.005 traj-1..5 10, 10, 1, 5, 10 of 10, 36/50);",
             UNIT + ":"]  # fmt: skip
    head = ("variant", *(f"traj-{i}" for i in range(1, 6)))
    table = []
    for name, rs in by_variant(rows).items():
        variant = variants.get(name)
        eps = param(variant, "eps")
        counts = per_trajectory(rs, eps) if eps is not None else None
        if counts is None:
            continue
        if param(variant, "reset_on_goal", False):
            lines.append(f"  {name}: Algorithm 3 was not run on the robot in the thesis")
            continue
        ours, theirs = sum(c.ours for c in counts), sum(c.theirs for c in counts)
        n = THESIS_ARENA_ATTEMPTS
        lines.append(f"  {name}: {ours}/{n} reached (thesis {theirs}/{n}): {_verdict(counts)}")
        table.append((name, *(f"{c.ours} vs {c.theirs}" for c in counts)))
    if len(lines) == 2:
        lines.append(f"  (no variant with the thesis' ε and its {THESIS_ARENA_ATTEMPTS} attempts)")
    if table:
        note = f"goals reached of {THESIS_ARENA_LAPS} per trajectory, ours vs the thesis':"
        lines += ["", note, "", markdown_table(head, table, left=1)]
    return "\n".join(lines)


def _verdict(counts: list[TrajectoryCount]) -> str:
    """A variant's finding against the thesis', naming every trajectory that differs."""
    differ = [c for c in counts if c.ours != c.theirs]
    if not differ:
        return "as in the thesis"
    which = ", ".join(f"traj-{c.trajectory} ({c.verdict})" for c in differ)
    if all(c.reproduced for c in differ):
        return f"goals missed as in the thesis, in other counts: {which}"
    return f"NOT reproduced on {which}"
