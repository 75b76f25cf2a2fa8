"""The calibration study (docs/calibration.md): the plant's physical keys, their effect on the
simulated robot, the map's scoring and drawing, and the shipped scenarios."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj import constants as C
from haic_mj.plants.mujoco import MujocoParams, MujocoRobot
from haic_mj.report.calibration import (
    Attempt,
    GridPoint,
    calibration_table,
    consistent,
    draw_map,
    signature,
    verdict,
)
from haic_mj.report.calibration_search import (
    Mechanism,
    feasible,
    mechanism,
    ranked,
    score,
    search_table,
    trajectory_g,
)
from haic_mj.scenario import ScenarioError, load_scenario

CALIB = SCENARIO_DIR / "thesis_calibration.yaml"
CALIBRATED = SCENARIO_DIR / "thesis_arena_calibrated.yaml"

#: Model arrays the physical keys may write.
TOUCHED = ("dof_frictionloss", "dof_damping", "geom_friction", "geom_priority", "geom_condim")


def _model(**kw):
    return MujocoRobot.from_params(MujocoParams(**kw))


def _ids(m, *names):
    return [m.geom(n).id for n in names]


def test_default_keys_leave_the_model_bitwise_unchanged():
    default, plain = _model(), MujocoRobot()
    compiled = mujoco.MjModel.from_xml_path(str(C.CODY_SCENE_XML))
    for name in (*TOUCHED, "body_mass", "actuator_gainprm", "actuator_biasprm"):
        a, b = getattr(default.model, name), getattr(plain.model, name)
        assert a.tobytes() == b.tobytes() == getattr(compiled, name).tobytes(), name
    assert default.facts.rest_z == plain.facts.rest_z
    assert default.facts.rest_tilt.tobytes() == plain.facts.rest_tilt.tobytes()
    # The scalar key writes the one number into both wheels and nothing else.
    new = _model(wheel_frictionloss=0.2)
    expected = plain.model.dof_frictionloss.copy()
    expected[plain.facts.wheel_dofs] = 0.2
    assert new.model.dof_frictionloss.tobytes() == expected.tobytes()


def test_physical_keys_reach_the_compiled_model():
    r = _model(
        wheel_frictionloss=[0.1, 0.2],
        wheel_damping=0.01,
        wheel_imbalance=0.5,
        tire_friction=[0.4, 0.8],
        caster_friction=[0.3, 0.0],
    )
    m, dofs = r.model, r.facts.wheel_dofs
    assert np.allclose(m.dof_frictionloss[dofs], [0.05, 0.3])  # [0.1, 0.2] x (0.5, 1.5)
    assert np.allclose(m.dof_damping[dofs], [0.005, 0.015])
    floor = m.geom("floor").id
    left, right, front, rear = _ids(m, "left_tire", "right_tire", "front_caster", "rear_caster")
    assert np.allclose(m.geom_friction[[left, right], 0], [0.4, 0.8])
    assert (m.geom_priority[[left, right]] > m.geom_priority[floor]).all()
    assert m.geom_condim[front] == 3 and np.isclose(m.geom_friction[front, 0], 0.3)
    assert m.geom_condim[rear] == 1  # 0: the roller stays frictionless
    # An ideal drive leaves out the wheel keys but keeps the tyre and caster ones.
    ideal = _model(drivetrain_resistance=False, wheel_frictionloss=0.3, caster_friction=0.2)
    assert (ideal.model.dof_frictionloss[ideal.facts.wheel_dofs] == 0).all()
    assert ideal.model.geom_condim[ideal.model.geom("front_caster").id] == 3


def _drive(robot, u, seconds):
    robot.reset(np.zeros((1, 3)))
    for _ in range(round(seconds / 0.1)):
        robot.apply(np.array([u]), 0.1)
    return robot.pose[0]


def test_unequal_breakaway_torque_turns_a_straight_command():
    """A stiffer right wheel lags its command, so a straight slow command turns right."""
    u = (0.01, 0.0)  # 0.2 rad/s at the wheels: above the left's breakaway, near the right's
    straight = _drive(_model(wheel_frictionloss=0.15), u, 3.0)
    skewed = _drive(_model(wheel_frictionloss=0.15, wheel_imbalance=0.6), u, 3.0)
    assert abs(straight[2]) < 2e-3
    assert skewed[2] < -0.01  # the left wheel is ahead: the robot turns right (θ < 0)


def test_dragging_casters_slow_a_weak_wheel_command():
    """Caster drag is a resistance the wheel servo has to overcome: less distance."""
    u = (0.02, 0.0)
    free = _drive(_model(), u, 3.0)
    dragged = _drive(_model(caster_friction=1.0), u, 3.0)
    assert dragged[0] < free[0] - 1e-3


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        ("plant.wheel_frictionloss=-0.1", "must be in [0, 10]"),
        ("plant.wheel_damping=[0.1,0.2,0.3]", "plant.wheel_damping"),
        ("plant.tire_friction=0", "must be in (0, 10]"),
        ("plant.wheel_imbalance=1", "plant.wheel_imbalance"),
        ("plant.caster_friction=.nan", "plant.caster_friction"),
    ],
)
def test_bad_physical_values_are_one_line_errors(value, needle):
    with pytest.raises(ScenarioError) as err:
        load_scenario(CALIB, [value])
    text = str(err.value)
    assert needle in text and "\n" not in text


def _point(big, small_fail):
    """A grid point: ε = 0.05 fails ``big`` goals; ε = 0.005 ``small_fail`` {traj: n} of 3."""
    p = GridPoint((("wheel_frictionloss", 0.1),))
    p.counts[0.05] = {t: [3 - (t in big), 3] for t in range(1, 6)}
    p.counts[0.005] = {t: [3 - small_fail.get(t, 0), 3] for t in range(1, 6)}
    return p


def test_consistency_follows_the_thesis_outcome():
    assert consistent(_point(set(), {3: 3, 4: 3}))  # 9/15 reached, all in traj-3/4
    assert consistent(_point(set(), {3: 2, 4: 2}))
    assert verdict(_point(set(), {4: 3})) == "partial"  # traj-4 alone: not both
    assert verdict(_point(set(), {4: 3, 2: 1})) == "partial"  # 3 of 4 failures in traj-4
    assert verdict(_point(set(), {4: 3, 2: 2})) == "no"  # 3 of 5: not concentrated
    assert not consistent(_point({2}, {3: 3, 4: 3}))  # ε = 0.05 must reach every goal
    assert not consistent(_point(set(), {}))  # ε = 0.005 must fail some
    assert not consistent(_point(set(), {1: 3, 2: 3}))  # ... in traj-3 and traj-4
    assert not consistent(_point(set(), {3: 3, 4: 3, 5: 3}))  # 6/15: too few reached


def test_map_and_table_mark_the_consistent_points(tmp_path):
    points = []
    for i, loss in enumerate((0.1, 0.15, 0.2)):
        for a in (0.0, 0.4):
            p = _point(set(), {3: 3, 4: 3} if (i, a) == (1, 0.4) else {4: 3} if i == 2 else {})
            p.values = (("wheel_frictionloss", loss), ("wheel_imbalance", a))
            points.append(p)
    text = calibration_table(points)
    assert text.count("**yes**") == 1 and text.count("| partial |") == 2
    assert "1 of 6 grid points consistent with the thesis; 2 partial" in text
    out = draw_map(points, tmp_path / "map.png")
    assert out.stat().st_size > 10_000


def test_signatures_read_the_thesis_mechanisms():
    t = np.arange(0, 60, 0.1)
    flat = np.zeros_like(t)
    att = Attempt(0, 3, False, t, {
        "pose_goal_frame": np.stack([flat, flat, 0.2 + flat], axis=1),
        "u": np.zeros((len(t), 2)),
        "ctrl.n": 0.004 + flat,
        "ctrl.mu_r": 0.3 + flat,
        "ctrl.o_T": flat,
        "ctrl.mu_r_p": 0.01 + flat,
    })  # fmt: skip
    s = signature(att, 0.005)
    assert s["theta_unsettled"] and s["n_near_eps"] and s["mu_r_off_o_T"] and s["mu_r_p_nonzero"]
    assert not s["n_below_eps"]
    att.signals["ctrl.n"] = 0.001 + flat  # the top layer switched off: μ_r held
    assert signature(att, 0.005)["n_below_eps"] and not signature(att, 0.005)["n_near_eps"]
    att.signals["ctrl.n"] = 0.1 + flat
    att.signals["ctrl.mu_r"] = flat
    assert not signature(att, 0.005)["n_near_eps"]
    assert not signature(att, 0.005)["mu_r_off_o_T"]


def test_shipped_calibration_scenarios_validate():
    sc = load_scenario(CALIB)
    assert len(sc.variants) == 2 * 3 * 5 * 2  # eps x breakaway x imbalance x caster drag
    assert sc.model.laps == 1 and sc.model.repeats >= 3
    assert not sc.model.record.enabled
    cal = load_scenario(CALIBRATED)
    assert cal.model.laps == 10
    # held out: the search chose its point on seed 0's runs, so the report runs seed 1
    assert (
        cal.model.seed != load_scenario(SCENARIO_DIR / "thesis_calibration_search.yaml").model.seed
    )
    assert {float(v.params.eps) for v in cal.variants} == {0.05, 0.005}


@pytest.mark.slow
def test_calibrated_model_fails_traj_3_then_traj_4_with_the_small_eps():
    """One lap of thesis_arena_calibrated: ε = 0.05 reaches all five goals with a larger
    |y_N| than ε = 0.005, which fails traj-3 and then traj-4, the robot's pair, and
    reaches the others (docs/calibration.md)."""
    from haic_mj.runner.executors import run_scenario

    res = run_scenario(load_scenario(CALIBRATED, ["laps=1", "record.enabled=false"]), workers=2)
    big = [r for r in res.rows if r["variant"] == "haic alg2 eps=0.05"]
    small = [r for r in res.rows if r["variant"] == "haic alg2 eps=0.005"]
    assert all(r["reached"] for r in big)
    assert [r["goal"] for r in small if not r["reached"]] == [3, 4]
    reached = [abs(r["y_N"]) for r in small if r["reached"]]
    assert np.median([abs(r["y_N"]) for r in big]) > 3 * np.median(reached)


#: The smallest calibration map: both ε over a two-point plant grid, one 2 s run each.
SMALLEST_MAP = """
description: the smallest calibration map
plant: {type: unicycle}
controllers:
  - type: haic
    grid: {eps: [0.05, 0.005]}
grid:
  plant.substeps: [1, 2]
starts: {type: poses, poses: [[0.5, 0.5, 0.5]]}
stop: {rule: duration, timeout: 2}
record: {enabled: false}
report: {figures: [calibration]}
"""


def test_report_names_the_map_a_figure_and_its_table_a_table(tmp_path):
    """`run --report` and `report DIR` name each file as what it is (calibration.md was
    printed as a figure)."""
    from tests.conftest import run_cli

    path, out = tmp_path / "map.yaml", tmp_path / "out"
    path.write_text(SMALLEST_MAP)
    ran = run_cli("run", str(path), "--out", str(out), "--workers", "1", "--report")
    reported = run_cli("report", str(out))
    for proc in (ran, reported):
        assert proc.returncode == 0, proc.stderr
        named = [line for line in proc.stdout.splitlines() if str(out / "figures") in line]
        assert named == [f"figure: {out / 'figures' / 'calibration_map.png'}",
                         f"table: {out / 'figures' / 'calibration.md'}"], named  # fmt: skip
    assert (out / "figures" / "calibration.md").read_text().strip()


# --- the search: scored per trajectory ------------------------------------------------------
def _search_point(small, big=(3, 3, 3, 3, 3), n=3, name="p"):
    """A search point from per-trajectory counts reached of ``n`` (ε = 0.005, ε = 0.05),
    with runs.csv-like rows: lap 1, run i for the i-th attempt, failures ``settled`` false."""
    p = GridPoint((("wheel_frictionloss", 0.1),))
    for eps, counts in ((0.005, small), (0.05, big)):
        p.counts[eps] = {t: [k, n] for t, k in enumerate(counts, 1)}
        p.names[eps] = f"{name} eps={eps}"
        p.rows[eps] = [{"variant": p.names[eps], "run": r, "lap": 1, "goal": t,
                        "reached": r < k, "settled": r < k}
                       for t, k in enumerate(counts, 1) for r in range(n)]  # fmt: skip
    return p


def test_the_thesis_own_counts_score_best():
    thesis = _search_point((10, 10, 1, 5, 10), big=(10,) * 5, n=10)
    assert score(thesis) == 0.0
    near = _search_point((3, 3, 0, 2, 3))  # the thesis' shares, as near as 3 attempts get
    swapped = _search_point((3, 3, 3, 0, 3))  # the grid's partial fit: traj-3 fine, traj-4 lost
    default = _search_point((3, 3, 3, 3, 3))  # the default model: every goal
    wrong = _search_point((0, 3, 0, 2, 3))  # traj-1 failing too
    assert 0 < score(near) < score(default) < score(wrong)
    assert score(swapped) == pytest.approx(score(default))  # 5/10 is as far from 0/3 as from 3/3
    assert trajectory_g(3, 3, 10) == 0.0 and trajectory_g(0, 3, 10) > trajectory_g(1, 3, 10) > 0
    # the G of one trajectory is the likelihood ratio of one shared share vs one each
    k, n, kt, nt = 1, 3, 5, 10
    ll = lambda k, n, q: k * np.log(q) + (n - k) * np.log(1 - q)  # noqa: E731
    own = ll(k, n, k / n) + ll(kt, nt, kt / nt)
    shared = ll(k, n, (k + kt) / (n + nt)) + ll(kt, nt, (k + kt) / (n + nt))
    assert trajectory_g(k, n, kt, nt) == pytest.approx(2 * (own - shared))


def test_eps_005_must_reach_48_of_50_scaled():
    ok = _search_point((3, 3, 0, 2, 3))
    lost_one = _search_point((3, 3, 0, 2, 3), big=(3, 3, 3, 2, 3))  # 14/15 < 48/50
    assert feasible(ok) and not feasible(lost_one)
    assert feasible(_search_point((3,) * 5, big=(10, 10, 10, 9, 10), n=10))  # 49/50
    better_but_infeasible = _search_point((10, 10, 1, 5, 10), big=(3, 3, 3, 0, 3), n=10)
    assert ranked([better_but_infeasible, ok]) == [ok, better_but_infeasible]


def test_mechanism_flags_read_the_chain_from_runs_csv():
    chain = _search_point((3, 3, 1, 2, 3))  # runs 1, 2 fail traj-3; run 2 also traj-4
    assert mechanism(chain) == Mechanism(traj3=2, traj4=1) and mechanism(chain).flag() == "chain?"
    alone = _search_point((3, 3, 3, 0, 3))  # traj-4 fails with traj-3 reached: no chain
    assert mechanism(alone) == Mechanism(traj3=0, traj4=0) and mechanism(alone).flag() == "no"
    settled = _search_point((3, 3, 1, 2, 3))
    for r in settled.rows[0.005]:
        r["settled"] = True  # traj-3 failed, but its heading settled: not the thesis' failure
    assert mechanism(settled).traj3 == 0 and mechanism(settled).flag() == "no"
    assert Mechanism(2, 1, 1, 1).flag() == "yes" and Mechanism(2, 1, 0, 1).flag() == "no"
    table = search_table([alone, chain])
    assert table.index("| 1 |") < table.index("chain?")
    assert "2 of 2 points feasible" in table


#: The smallest search: both ε over a 4-point design of the unicycle, one 5 s run each.
SMALLEST_SEARCH = """
description: the smallest calibration search
plant: {type: unicycle}
controllers:
  - type: haic
    grid: {eps: [0.05, 0.005]}
starts: {type: poses, poses: [[0.5, 0.5, 0.5]]}
goals: [[0, 0, 0], [0.2, 0, 0], [0, 0.2, 0], [0.2, 0.2, 0], [0, 0, 0]]
stop: {rule: tolerance, timeout: 1}
record: {enabled: true, every: 2}
report: {figures: [calibration]}
design:
  type: sobol
  points: 4
  keys: {plant.substeps: [1, 3], sensor.sigma_n: [0, 1.0e-6]}
"""


def test_a_search_report_ranks_draws_and_writes_its_refinement(tmp_path):
    """`haic-mj report` of a (tiny, real) search: the ranked table with its mechanism
    columns read from record.npz, the map, and two scenarios that run as they are."""
    from tests.conftest import run_cli

    path, out = tmp_path / "search.yaml", tmp_path / "out"
    path.write_text(SMALLEST_SEARCH)
    ran = run_cli("run", str(path), "--out", str(out), "--workers", "1", "--report")
    assert ran.returncode == 0, ran.stderr
    figures = out / "figures"
    table = (figures / "calibration.md").read_text()
    assert table.count("| substeps=") == 0 and table.count("\n| ") == 1 + 4  # head + 4 points
    assert "mu_r off o_T" in table and " - | - | no |" not in table  # the record was read
    assert (figures / "calibration_map.png").stat().st_size > 10_000
    confirm = load_scenario(figures / "calibration_confirm.yaml")
    assert confirm.model.laps == 10 and 0 < len(confirm.variants) <= 10
    assert confirm.model.report.figures == ["calibration", "thesis"]
    refine = load_scenario(figures / "calibration_refine.yaml")
    assert len(refine.variants) == 2 * 32 and refine.model.laps == 3
