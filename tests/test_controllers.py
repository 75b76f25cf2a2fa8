"""HAIC and AIC against the equations of docs/equations.md.

The gradient tests write the free energies (3-22) and (3-34) down independently of the
package and differentiate them by central finite differences: every belief update must
equal the moving-frame gradient step ``Dμ̃ − κ ∂F/∂μ̃`` (3-13) and the action update
``−κ_u ∂F/∂u`` (3-15). A sign slip such as the thesis' printed (3-24) fails them.
"""

from __future__ import annotations

import numpy as np
import pytest

from haic_mj.controllers.aic import AIC, AICParams, BottomState, bottom_init, bottom_step
from haic_mj.controllers.base import Observation
from haic_mj.controllers.haic import HAIC, HAICParams, top_step
from haic_mj.plants.unicycle import Unicycle
from haic_mj.registry import controller_params

H = 1e-6


def F_bottom(mu, mu_p, mu_pp, o, u, mu_ref, P):
    """(3-22) written from docs/equations.md for one run; o' is recomputed from u (3-20)."""
    o_p = np.array([np.cos(o[2]) * u[0], np.sin(o[2]) * u[0], u[1]])
    e = [o - mu, o_p - mu_p, mu_p + mu - mu_ref, mu_pp + mu_p]
    return 0.5 * sum(float(np.sum(np.asarray(pi) * ei**2)) for pi, ei in zip(P, e, strict=True))


def F_top(mu_r, mu_r_p, o_T, pi_oT, pi_r):
    """(3-34), docs/equations.md."""
    return 0.5 * (pi_oT * (o_T - mu_r) ** 2 + pi_r * (mu_r + mu_r_p) ** 2)


def fd(f, x, i):
    xp, xm = x.copy(), x.copy()
    xp[i] += H
    xm[i] -= H
    return (f(xp) - f(xm)) / (2 * H)


@pytest.mark.parametrize("seed", range(5))
def test_bottom_updates_are_the_free_energy_gradient(seed):
    rng = np.random.default_rng(seed)
    p = AICParams(
        T=0.1,
        kappa_mu=rng.uniform(0.3, 2),
        kappa_u=rng.uniform(0.3, 2),
        pi_o=tuple(rng.uniform(0.2, 3, 3)),
        pi_o_p=tuple(rng.uniform(0.2, 3, 3)),
        pi_mu=tuple(rng.uniform(0.2, 3, 3)),
        pi_mu_p=tuple(rng.uniform(0.2, 3, 3)),
    )
    P = (p.pi_o, p.pi_o_p, p.pi_mu, p.pi_mu_p)
    mu, mu_p, mu_pp, o, mu_ref = (rng.normal(size=3) for _ in range(5))
    u = rng.normal(size=2)
    o_p = np.array([np.cos(o[2]) * u[0], np.sin(o[2]) * u[0], u[1]])
    s = BottomState(mu[None], mu_p[None], mu_pp[None], u[None])
    new, F = bottom_step(s, o[None], o_p[None], mu_ref[None], p)

    assert F[0] == pytest.approx(F_bottom(mu, mu_p, mu_pp, o, u, mu_ref, P), rel=1e-12)
    for i in range(3):
        g_mu = fd(lambda x: F_bottom(x, mu_p, mu_pp, o, u, mu_ref, P), mu, i)
        g_mu_p = fd(lambda x: F_bottom(mu, x, mu_pp, o, u, mu_ref, P), mu_p, i)
        g_mu_pp = fd(lambda x: F_bottom(mu, mu_p, x, o, u, mu_ref, P), mu_pp, i)
        # (3-13): μ̇ = μ' − κ ∂F/∂μ, μ̇' = μ'' − κ ∂F/∂μ', μ̇'' = 0 − κ ∂F/∂μ''
        assert (new.mu[0, i] - mu[i]) / p.T == pytest.approx(mu_p[i] - p.kappa_mu * g_mu, abs=1e-6)
        assert (new.mu_p[0, i] - mu_p[i]) / p.T == pytest.approx(
            mu_pp[i] - p.kappa_mu * g_mu_p, abs=1e-6
        )
        assert (new.mu_pp[0, i] - mu_pp[i]) / p.T == pytest.approx(-p.kappa_mu * g_mu_pp, abs=1e-6)
    for j in range(2):
        # (3-15): u̇ = −κ_u ∂F/∂o ∂o/∂u = −κ_u ∂F/∂u through o'(u)
        g_u = fd(lambda x: F_bottom(mu, mu_p, mu_pp, o, x, mu_ref, P), u, j)
        assert (new.u[0, j] - u[j]) / p.T == pytest.approx(-p.kappa_u * g_u, abs=1e-6)


@pytest.mark.parametrize("switch", [(1.0, 0.0), (0.0, 1.0), (0.7, 0.4)])
def test_top_updates_are_the_free_energy_gradient(switch):
    rng = np.random.default_rng(42)
    pi_oT, pi_r = switch
    kappa_r, T = 1.3, 0.1
    x = rng.normal(size=2)  # μ_r, μ_r'
    o_T = rng.uniform(-1.5, 1.5)
    mu_r, mu_r_p, F = top_step(x[:1], x[1:], np.array([o_T]), pi_oT, pi_r, kappa_r, T)
    assert F[0] == pytest.approx(F_top(x[0], x[1], o_T, pi_oT, pi_r))
    g = [fd(lambda y: F_top(y[0], y[1], o_T, pi_oT, pi_r), x, i) for i in range(2)]
    assert (mu_r[0] - x[0]) / T == pytest.approx(x[1] - kappa_r * g[0], abs=1e-6)
    assert (mu_r_p[0] - x[1]) / T == pytest.approx(-kappa_r * g[1], abs=1e-6)


def test_haic_step_order_follows_algorithm_2():
    """Bottom beliefs use μ_r[k]; o_T and the switch use the *updated* μ'."""
    rng = np.random.default_rng(3)
    ctrl = HAIC(HAICParams(eps=0.05))
    o0 = rng.normal(size=(4, 3))
    ctrl.reset(Observation.first(o0))
    for _ in range(5):
        o = o0 + 0.01 * rng.normal(size=(4, 3))
        ctrl.step(Observation(o, np.zeros(4, bool)))
        s = ctrl.signals()
        o_T = np.arctan(s["mu_p"][:, 1] / (s["mu_p"][:, 0] + 1e-5))
        assert np.array_equal(s["o_T"], o_T)
        assert np.array_equal(s["n"], np.hypot(s["mu_p"][:, 0], s["mu_p"][:, 1]))
        assert np.array_equal(s["sigma_oT_inv"], (s["n"] >= 0.05).astype(float))
        assert np.array_equal(s["sigma_oT_inv"] + s["sigma_mur_inv"], np.ones(4))


def test_haic_with_zero_reference_heading_is_aic():
    """With μ_r pinned at 0 by a huge ε, HAIC's bottom layer is Algorithm 1 exactly."""
    o = np.random.default_rng(5).normal(size=(3, 3))
    aic, haic = AIC(), HAIC(HAICParams(eps=1e9))
    for c in (aic, haic):
        c.reset(Observation.first(o))
    for _ in range(20):
        ua = aic.step(Observation(o, np.zeros(3, bool)))
        uh = haic.step(Observation(o, np.zeros(3, bool)))
        assert np.array_equal(ua, uh)
    assert np.all(haic.signals()["mu_r"] == 0.0)


def _closed_loop(ctrl, z0, steps):
    plant = Unicycle()
    plant.reset(z0)
    ctrl.reset(Observation.first(plant.pose))
    for _ in range(steps):
        u = ctrl.step(Observation(plant.pose, np.zeros(len(z0), bool)))
        plant.apply(u, 0.1)
    return plant.pose, u


def test_aic_never_moves_from_the_thesis_counterexample():
    """(3-27), (3-28): from z = [0, 1, 0] at rest the action gradient is exactly zero."""
    z, u = _closed_loop(AIC(), np.array([[0.0, 1.0, 0.0]]), 2000)
    assert np.array_equal(z, [[0.0, 1.0, 0.0]])
    assert np.array_equal(u, [[0.0, 0.0]])


def test_haic_converges_from_the_thesis_counterexample():
    z, u = _closed_loop(HAIC(HAICParams(eps=1e-3)), np.array([[0.0, 1.0, 0.0]]), 2000)
    assert np.all(np.abs(z[0, [0, 2]]) < 1e-3) and abs(z[0, 1]) < 0.01
    assert np.all(np.abs(u) < 1e-3)


def test_algorithm_3_reinitialises_on_goal_change_algorithm_2_does_not():
    o = np.array([[0.3, -0.2, 0.1], [0.3, -0.2, 0.1]])
    a2, a3 = HAIC(HAICParams()), HAIC(HAICParams(reset_on_goal=True))
    for c in (a2, a3):
        c.reset(Observation.first(o))
        for _ in range(30):
            c.step(Observation(o, np.zeros(2, bool)))
    new = np.array([[1.0, 1.0, -1.0], [1.0, 1.0, -1.0]])
    changed = np.array([True, False])
    u_before = a3.signals()["u"].copy()
    mu_r_before = a2.signals()["mu_r"].copy()
    a2.step(Observation(new, changed))
    a3.step(Observation(new, changed))
    s3 = a3.signals()
    # Run 0 of Algorithm 3 restarted from μ = o, μ_r = μ_r' = 0, then took one step.
    fresh = HAIC(HAICParams())
    fresh.reset(Observation.first(new[:1]))
    # Algorithm 3 keeps the physical input, so μ' = o'[0] is the velocity it implies.
    fresh._bottom = bottom_init(new[:1], u_before[:1])
    fresh.step(Observation(new[:1], np.zeros(1, bool)))
    for key in ("mu", "mu_p", "mu_pp", "mu_r", "mu_r_p", "u"):
        assert np.allclose(s3[key][0], fresh.signals()[key][0], rtol=0, atol=1e-15), key
    # Run 1 (no change) and Algorithm 2 carry their beliefs: μ_r moved by one step only.
    assert abs(a2.signals()["mu_r"][0] - mu_r_before[0]) < 0.2
    assert np.array_equal(s3["mu_r"][1], a2.signals()["mu_r"][1])


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"eps": -1e-3}, "eps: must be > 0"),
        ({"epsilon": 1}, "epsilon: unknown parameter"),
        ({"T": 0.2}, "T: the control period"),
        ({"pi_o": [1, 1]}, "pi_o"),
        ({"kappa_mu": {"a": 1}}, "kappa_mu"),
    ],
)
def test_params_reject_bad_values(values, match):
    with pytest.raises(ValueError, match=match):
        controller_params("haic", values, dt=0.1)


def test_params_accept_expressions_and_defaults_are_the_thesis():
    p = controller_params("haic", {"eps": "1/100"}, dt=0.1)
    assert p.eps == 0.01
    d = HAICParams()
    assert (d.T, d.kappa_mu, d.kappa_u, d.kappa_r) == (0.1, 1.0, 1.0, 1.0)
    assert d.pi_o == d.pi_o_p == d.pi_mu == d.pi_mu_p == (1.0, 1.0, 1.0)
    assert d.reset_on_goal is False
