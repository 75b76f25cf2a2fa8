"""Robust HAIC: the three failures of the thesis with its HAIC, and each remedy alone.

Every failure is reproduced with the thesis preset (``HAICParams``) and shown gone with
one option of ``HAICParams`` switched on; the preset ``robust_haic`` (every remedy on) has
to fix the kidnap that thesis HAIC cannot and stay close to thesis HAIC on the nominal
sweep of section 4-1. The closed loops drive the ideal unicycle directly, as
``_closed_loop`` in ``tests/test_controllers.py`` does.
"""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.controllers.base import Observation
from haic_mj.controllers.haic import HAIC, HAICParams, RobustHAICParams
from haic_mj.controllers.haic_single import HAICSingle
from haic_mj.metrics import is_converged, stage_cost
from haic_mj.plants.unicycle import Unicycle
from haic_mj.registry import controller_class, controller_params
from haic_mj.runner.executors import run_scenario
from haic_mj.scenario import load_scenario

T = 0.1
NOISE_START = [-np.sqrt(3) / 2, -np.sqrt(3) / 2, 0.0]  # section 4-2


def arc_starts(phi_deg: np.ndarray) -> np.ndarray:
    """The thesis' sweep starts z[0] = [cos φ, sin φ, φ] (4-2)."""
    phi = np.radians(phi_deg)
    return np.stack([np.cos(phi), np.sin(phi), phi], axis=1)


def closed_loop(params, z0, steps, sigma_n=0.0, seed=0, before=None, keep=(), rows=None):
    """Unicycle + HAIC; ``before(k, plant, ctrl)`` may disturb the plant before period k
    and return the ``goal_changed`` mask of that period (None: no goal change).

    Returns the true poses ``(steps, B, 3)``, inputs ``(steps, B, 2)`` and the signals
    named in ``keep`` ``(steps, B, ...)``. ``sigma_n`` is the variance of the white pose
    noise of (4-5), drawn for all of ``z0`` from one seeded generator; ``rows`` runs only
    those rows of ``z0``, with the noise they get in the full batch.
    """
    z0 = np.asarray(z0, dtype=float)
    rows = np.arange(len(z0)) if rows is None else np.atleast_1d(rows)
    B = len(rows)
    rng = np.random.default_rng(seed)
    std = np.sqrt(sigma_n)

    def noise():
        return std * rng.standard_normal((len(z0), 3))[rows]

    plant, ctrl = Unicycle(), HAIC(params)
    plant.reset(z0[rows])
    ctrl.reset(Observation.first(plant.pose + noise()))
    Z, U, S = [], [], {k: [] for k in keep}
    for k in range(steps):
        changed = before(k, plant, ctrl) if before is not None else None
        changed = np.zeros(B, bool) if changed is None else changed
        z = plant.pose
        u = ctrl.step(Observation(z + noise(), changed))
        Z.append(z)
        U.append(u)
        for name in keep:
            S[name].append(ctrl.signals()[name].copy())
        plant.apply(u, T)
    return np.array(Z), np.array(U), {k: np.array(v) for k, v in S.items()}


def convergence_step(Z, U):
    """First period of the thesis' convergence test (4-1) per run, −1 if none."""
    ok = np.array([is_converged(z, u, 1e-3) for z, u in zip(Z, U, strict=True)])
    return np.where(ok.any(axis=0), ok.argmax(axis=0), -1)


# --------------------------------------------------------------------------- options


def test_defaults_are_the_thesis_and_the_preset_turns_every_remedy_on():
    d = HAICParams()
    assert d.robust_options == ()
    assert (d.clear_rate_on_switch, d.hysteresis, d.eps_adapt, d.continuous_o_T) == (
        False, 1.0, 0.0, False,
    )  # fmt: skip
    r = HAICParams.robust(eps=0.01)
    assert isinstance(r, RobustHAICParams) and isinstance(r, HAICParams) and r.eps == 0.01
    assert r.robust_options == ("clear_rate_on_switch", "hysteresis", "eps_adapt", "continuous_o_T")
    # Only the remedies differ from the thesis preset.
    differ = {name for name in HAICParams.model_fields if getattr(d, name) != getattr(r, name)}
    assert differ == {"eps", *r.robust_options}


def test_robust_haic_is_a_scenario_controller():
    assert controller_class("robust_haic").Params is RobustHAICParams
    p = controller_params("robust_haic", {"eps": "1/100"}, dt=0.1)
    assert isinstance(p, RobustHAICParams) and p.eps == 0.01 and p.hysteresis > 1
    p = controller_params("haic", {"hysteresis": 3, "continuous_o_T": True}, dt=0.1)
    assert type(p) is HAICParams and p.robust_options == ("hysteresis", "continuous_o_T")
    sc = load_scenario(
        SCENARIO_DIR / "thesis_sweep.yaml",
        overrides=["controllers=[{type: robust_haic, params: {hysteresis: 4}}]"],
    )
    assert sc.variants[0].params == RobustHAICParams(hysteresis=4.0)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"hysteresis": 0.5}, "hysteresis: must be >= 1"),
        ({"eps_adapt": -1}, "eps_adapt: must be >= 0"),
        ({"eps_adapt_tau": 0.01}, "eps_adapt_tau: must be >= the control period"),
        ({"continuous_o_T": "sometimes"}, "continuous_o_T"),
        ({"o_T_margin": 2.0}, "o_T_margin: must be in"),
    ],
)
def test_robust_params_reject_bad_values(values, match):
    with pytest.raises(ValueError, match=match):
        controller_params("robust_haic", values, dt=0.1)


def test_thesis_preset_switch_is_the_single_threshold():
    """With every option off the new signals are constants and the switch is n ≥ ε."""
    p = HAICParams(eps=0.01)
    _, _, S = closed_loop(p, arc_starts(np.array([30.0, 120.0])), 400, sigma_n=1e-4,
                          keep=("n", "sigma_oT_inv", "eps_eff", "n_spread"))  # fmt: skip
    assert np.all(S["eps_eff"] == 0.01) and np.all(S["n_spread"] == 0.0)
    assert np.array_equal(S["sigma_oT_inv"], (S["n"] >= 0.01).astype(float))


def test_hysteresis_enters_below_eps_and_leaves_above_h_eps():
    p = HAICParams(eps=0.01, hysteresis=3.0)

    def kidnap(k, plant, ctrl):  # back out to a start once the heading branch holds
        if k == 450:
            plant.set_pose(np.ones(2, bool), arc_starts(np.array([60.0, 150.0])))

    _, _, S = closed_loop(p, arc_starts(np.array([30.0, 120.0])), 600, sigma_n=1e-3,
                          before=kidnap, keep=("n", "sigma_oT_inv", "eps_eff"))  # fmt: skip
    on, n, thr = S["sigma_oT_inv"] > 0, S["n"], S["eps_eff"]
    prev = np.vstack([np.ones((1, 2), bool), on[:-1]])
    assert np.array_equal(thr, np.where(prev, 0.01, 0.03))
    assert np.array_equal(on, n >= thr)
    assert (~on).any() and (prev & ~on).any() and (~prev & on).any()  # both edges happen


def test_results_do_not_depend_on_the_batch():
    """All new state is per run: a run computed alone equals the same run in a batch."""
    z0 = arc_starts(np.array([10.0, 80.0, 95.0, 170.0]))
    kick = np.array([0.0, 0.3, -0.2, 0.1])  # a sideways push at 30 s, different per run
    p = RobustHAICParams()

    def pusher(dy):
        def before(k, plant, ctrl):
            if k == 300:
                z = plant.pose
                z[:, 1] += dy
                plant.set_pose(np.ones(len(z), bool), z)

        return before

    keep = ("eps_eff", "n_spread", "mu_r_p")
    _, Ub, Sb = closed_loop(p, z0, 600, sigma_n=1e-4, before=pusher(kick), keep=keep)
    for i in range(len(z0)):
        _, U1, S1 = closed_loop(p, z0, 600, 1e-4, before=pusher(kick[i]), keep=keep, rows=i)
        assert np.array_equal(U1[:, 0], Ub[:, i])
        for name in keep:
            assert np.array_equal(S1[name][:, 0], Sb[name][:, i]), name


@pytest.mark.parametrize("reset_on_goal", [False, True])
@pytest.mark.parametrize("preset", [HAICParams, RobustHAICParams], ids=["thesis", "robust"])
def test_single_robot_haic_matches_the_batched_one(preset, reset_on_goal):
    """HAICSingle (Python floats) is the batched HAIC, through noise and a goal change."""
    p = preset(eps=1e-3, reset_on_goal=reset_on_goal)
    rng = np.random.default_rng(0)
    batched, single = HAIC(p), HAICSingle(p)
    plant = Unicycle()
    plant.reset(np.array([[0.6, 0.8, 0.9]]))
    batched.reset(Observation.first(plant.pose))
    single.reset(*plant.pose[0])
    for k in range(1500):
        changed = k == 700
        if changed:  # a new goal: the frame jumps
            plant.set_pose(np.array([True]), np.array([[-0.5, 0.4, 2.0]]))
        z = plant.pose + 0.01 * rng.standard_normal((1, 3))  # noise: ε adapts, n chatters
        u = batched.step(Observation(z, np.array([changed])))
        v, w = single.step(*z[0], goal_changed=changed)
        assert (v, w) == pytest.approx(tuple(u[0]), abs=1e-12)
        assert single.eps_eff == pytest.approx(batched.signals()["eps_eff"][0], abs=1e-12)
        plant.apply(u, 0.1)
    assert single.mu_r == pytest.approx(batched.signals()["mu_r"][0], abs=1e-12)
    if p.eps_adapt > 0:
        assert batched.signals()["n_spread"][0] > 0  # the adaptation did work


def test_algorithm_3_also_reinitialises_the_switch_state():
    o = np.array([[0.003, -0.002, 0.1], [0.003, -0.002, 0.1]])
    p = RobustHAICParams(reset_on_goal=True)
    ctrl = HAIC(p)
    ctrl.reset(Observation.first(o))
    rng = np.random.default_rng(1)
    for _ in range(300):  # at the goal with noise: heading branch, ε adapted upwards
        ctrl.step(Observation(o + 0.01 * rng.standard_normal((2, 3)), np.zeros(2, bool)))
    assert np.all(ctrl.signals()["sigma_mur_inv"] == 1) and np.all(ctrl.signals()["n_spread"] > 0)
    ctrl.step(Observation(np.array([[1.0, 1.0, -1.0]] * 2), np.array([True, False])))
    s = ctrl.signals()
    assert s["n_spread"][0] == 0.0 and s["eps_eff"][0] == p.eps  # fresh, o_T branch threshold
    assert s["n_spread"][1] > 0.0


# --------------------------------------------------------------------------- failure 1


KIDNAP_TO = np.array([-0.5, 0.5, -np.pi / 2])  # goal frame
KIDNAP_DELAY = 10  # periods after the first switch to the heading branch
BUDGET = 900  # periods after the kidnap: the arena's 90 s attempt timeout


def kidnap_after_first_switch(params, phi_deg, goal_switch=False):
    """Each run is kidnapped 1 s after it first reached the heading branch (n < ε).

    That second is when the heading branch has built the largest ``μ_r'`` (it peaks
    1/κ_r after the switch, at about ``−μ_r/e``); the kidnap makes ``n ≥ ε`` again.
    ``goal_switch`` flags that period as a goal change instead: the same jump of the
    goal-frame pose, seen by the controller as a new goal (Algorithm 3 then acts).
    Returns (periods to converge after the kidnap or −1, ``μ_r'`` at the kidnap, and the
    largest ``|μ_r'|`` over the o_T-branch periods after it).
    """
    z0 = arc_starts(phi_deg)
    B = len(z0)
    first, kidnapped = np.full(B, -1), np.full(B, -1)

    def before(k, plant, ctrl):
        if k == 0:
            return
        s = ctrl.signals()
        first[(first < 0) & (s["sigma_mur_inv"] > 0)] = k
        now = (first >= 0) & (kidnapped < 0) & (k == first + KIDNAP_DELAY)
        kidnapped[now] = k
        plant.set_pose(now, np.tile(KIDNAP_TO, (B, 1)))
        return now if goal_switch else None

    steps = 700 + BUDGET
    Z, U, S = closed_loop(params, z0, steps, before=before, keep=("mu_r_p", "sigma_oT_inv"))
    assert np.all((kidnapped > 0) & (kidnapped + BUDGET <= steps))
    after, rate_at, stale = np.full(B, -1), np.zeros(B), np.zeros(B)
    for i in range(B):
        k0 = kidnapped[i]
        n = convergence_step(Z[k0 : k0 + BUDGET, i : i + 1], U[k0 : k0 + BUDGET, i : i + 1])[0]
        after[i] = n
        rate_at[i] = S["mu_r_p"][k0 - 1, i]
        window = slice(k0, k0 + (n if n >= 0 else BUDGET))
        on_oT = S["sigma_oT_inv"][window, i] > 0
        stale[i] = np.abs(S["mu_r_p"][window, i][on_oT]).max()
    return after, rate_at, stale


PHI_KIDNAP = np.arange(0.0, 181.0, 5.0)  # 37 starts of the sweep


@pytest.fixture(scope="module")
def kidnap():
    variants = {
        "thesis": HAICParams(),
        "algorithm 3": HAICParams(reset_on_goal=True),
        "clear": HAICParams(clear_rate_on_switch=True),
        "robust": RobustHAICParams(),
    }
    return {name: kidnap_after_first_switch(p, PHI_KIDNAP) for name, p in variants.items()}


def test_kidnap_leaves_thesis_haic_away_from_the_goal_robust_haic_reaches_it(kidnap):
    """(5-2), (5-3): a kidnap with a non-zero μ_r' defeats Algorithms 2 and 3 alike.

    The thesis' own remedy (Algorithm 3) only acts on a goal change, so it does nothing
    here; robust HAIC converges from every start within the attempt's 90 s.
    """
    after, rate, _ = kidnap["thesis"]
    assert np.abs(rate).max() > 0.5  # a heading-branch μ_r' of up to ≈ −μ_r/e
    assert (after < 0).sum() >= 5  # not converged 90 s after the kidnap
    assert np.array_equal(kidnap["algorithm 3"][0], after)
    robust_after = kidnap["robust"][0]
    assert np.all(robust_after >= 0)
    assert robust_after.max() < 800


def test_clear_rate_on_switch_alone_removes_the_stale_rate(kidnap):
    """Thesis: μ_r' stays frozen through the o_T branch (dμ_r'/dt = 0 there), so
    dμ_r/dt = μ_r' + (o_T − μ_r) tracks o_T + μ_r', not o_T (Fig. 5-11). Cleared on the
    switch back, μ_r' is exactly zero on the o_T branch and every start converges."""
    after, _, stale = kidnap["thesis"]
    assert np.median(stale) > 0.2 and stale.max() > 0.5
    clear_after, _, clear_stale = kidnap["clear"]
    assert np.all(clear_stale == 0.0)
    assert (after < 0).sum() >= 5  # thesis: not converged within 90 s (measured 8 of 37)
    assert np.all(clear_after >= 0) and clear_after.max() < 800  # all within 80 s


def test_goal_switch_algorithm_2_keeps_the_stale_rate_algorithm_3_and_the_option_do_not():
    """Traj-3 → traj-4 of section 5-2: the same jump as a new goal. Algorithm 3 (the
    thesis' remedy) re-initialises μ_r' and fixes it; so does clear_rate_on_switch under
    Algorithm 2, which needs no goal-change signal. Algorithm 3 clears μ_r' only at the
    goal change: a later dip of n below ε builds a new one, carried on the o_T branch
    again (the thesis' closing remark of 5-2), which the option also removes."""
    phi = PHI_KIDNAP[::2]
    a2, rate, _ = kidnap_after_first_switch(HAICParams(), phi, goal_switch=True)
    assert np.abs(rate).max() > 0.5 and (a2 < 0).sum() >= 3
    a3, _, stale3 = kidnap_after_first_switch(HAICParams(reset_on_goal=True), phi, True)
    assert np.all(a3 >= 0) and a3.max() < 800
    assert stale3.max() > 0.1
    clear, _, stale = kidnap_after_first_switch(HAICParams(clear_rate_on_switch=True), phi, True)
    assert np.all(clear >= 0) and clear.max() < 800 and np.all(stale == 0.0)


# --------------------------------------------------------------------------- failure 2


@pytest.fixture(scope="module")
def noisy():
    """Section 4-2 at its worst: ε = 1e-3 below noise of variance σ_n = 1e-3, 100 s, 10 runs."""
    z0 = np.tile(NOISE_START, (10, 1))
    out = {}
    for name, p in {
        "thesis": HAICParams(eps=1e-3),
        "hysteresis": HAICParams(eps=1e-3, hysteresis=10.0),
        "eps_adapt": HAICParams(eps=1e-3, eps_adapt=20.0),
        "robust": RobustHAICParams(eps=1e-3),
    }.items():
        Z, _, S = closed_loop(p, z0, 1000, sigma_n=1e-3, seed=1, keep=("sigma_oT_inv",))
        switches = np.abs(np.diff(S["sigma_oT_inv"][500:], axis=0)).sum(axis=0)  # last 50 s
        theta = np.abs(Z[800:, :, 2]).max(axis=0)  # last 20 s
        out[name] = (switches, theta)
    return out


def test_eps_below_the_noise_chatters_with_the_thesis_switch(noisy):
    """Fig. 4-16: n hovers around ε, σ flips tens of times and θ never settles."""
    switches, theta = noisy["thesis"]
    assert np.all(switches >= 20)
    assert np.median(theta) > 0.2


@pytest.mark.parametrize("option", ["hysteresis", "eps_adapt", "robust"])
def test_each_switch_remedy_alone_settles_theta_in_the_same_noise(noisy, option):
    """Same noise, same seeds: at most a few late switches (measured ≤ 5 against the
    thesis' 25-60 per run) and θ held within the noise floor (≤ 0.015 rad measured)."""
    switches, theta = noisy[option]
    assert np.median(switches) == 0 and switches.sum() < 0.05 * noisy["thesis"][0].sum()
    assert theta.max() < 0.03


# --------------------------------------------------------------------------- failure 3


@pytest.fixture(scope="module")
def band():
    """Section 4-1, Figures 4-2 and 4-7: the 251 starts 80.0°, 80.1°, ..., 105.0°."""
    phi = np.arange(800, 1051) / 10
    out = {}
    for name, p in {
        "thesis": HAICParams(),
        "continuous": HAICParams(continuous_o_T=True),
    }.items():
        Z, U, S = closed_loop(p, arc_starts(phi), 1000, keep=("o_T", "sigma_oT_inv"))
        N = convergence_step(Z, U)
        assert np.all(N >= 0), name
        counted = np.arange(len(Z))[:, None] <= N[None, :]  # J runs up to N (4-3)
        c = np.stack([np.sum(stage_cost(z, u), axis=0) for z, u in zip(Z, U, strict=True)])
        J = (c * counted).sum(axis=0)
        flips = (np.abs(np.diff(S["o_T"], axis=0)) > 2.0) & (S["sigma_oT_inv"][1:] > 0)
        out[name] = (phi, J, (flips & counted[1:]).sum())
    return out


def _roughness(phi, J):
    """Total variation and largest step of J between neighbouring starts, leaving out the
    split at φ = 90° itself (there the start is symmetric and either turn is right)."""
    dJ = np.abs(np.diff(J))
    keep = ~np.isin(np.round(phi[:-1], 1), (89.9, 90.0))
    return dJ[keep].sum(), dJ[keep].max()


def test_arctan_branch_flip_makes_J_jump_and_continuous_o_T_smooths_it(band):
    """Thesis: o_T jumps by π when μ'_x changes sign, the heading reference swings
    through 0 and J jumps between starts 0.1° apart (80° ≤ φ ≤ 105°). With the
    representative nearest to μ_r, fewer π-jumps and a J(φ) with a single step at 90°."""
    phi, J, flips = band["thesis"]
    tv, step = _roughness(phi, J)
    _, Jc, flips_c = band["continuous"]
    tv_c, step_c = _roughness(phi, Jc)
    assert step > 15.0 and tv > 150.0
    assert step_c < 0.5 * step and tv_c < 0.3 * tv
    assert flips_c < 0.7 * flips


# --------------------------------------------------------------------------- nominal cost


def test_robust_haic_stays_within_10_percent_of_thesis_haic_on_the_sweep():
    """Section 4-1 sweep, ε = 1e-3 (both presets' default): the remedies must not make the
    nominal case worse. Measured: median J 96.0 → 103.4, median t_conv 66.2 → 64.4 s."""
    sc = load_scenario(
        SCENARIO_DIR / "thesis_sweep.yaml",
        overrides=["controllers=[{type: haic}, {type: robust_haic}]"],
    )
    rows = run_scenario(sc, workers=1).rows
    med = {}
    for name in ("haic", "robust_haic"):
        mine = [r for r in rows if r["variant"] == name]
        assert len(mine) == 1801 and all(r["converged"] for r in mine), name
        med[name] = (np.median([r["J"] for r in mine]), np.median([r["t_conv"] for r in mine]))
    (J0, t0), (J1, t1) = med["haic"], med["robust_haic"]
    assert abs(J1 / J0 - 1) < 0.10 and abs(t1 / t0 - 1) < 0.10
