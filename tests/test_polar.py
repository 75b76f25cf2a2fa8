"""Tests of the polar-coordinate pose controller, closed around an exact unicycle."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from haic_mj.controllers.base import Observation
from haic_mj.controllers.polar import Polar, PolarParams, polar_coordinates
from haic_mj.frames import wrap_angle
from haic_mj.registry import controller_params
from tests.conftest import converged, unicycle_step

T = 0.1


def close_loop(ctrl: Polar, z0: np.ndarray, t_max: float = 60.0):
    """Run the whole horizon. Return (t_conv, final z, max |v|, max |ω|)."""
    z = z0.copy()
    ctrl.reset(Observation.first(z))
    t_conv = np.full(len(z), np.nan)
    v_max = w_max = 0.0
    for k in range(round(t_max / T)):
        u = ctrl.step(Observation.first(z))
        v_max, w_max = max(v_max, np.abs(u[:, 0]).max()), max(w_max, np.abs(u[:, 1]).max())
        t_conv[np.isnan(t_conv) & converged(z, u)] = k * T
        z = unicycle_step(z, u)
    return t_conv, z, v_max, w_max


def grid_starts() -> np.ndarray:
    """Starts all round the goal, each in 12 headings: the goal ahead, aside and behind."""
    xy = [-1.5, -0.5, 0.5, 1.5]
    th = np.deg2rad(np.arange(-150.0, 181.0, 30.0))
    return np.array([[x, y, t] for x, y, t in itertools.product(xy, xy, th)])


def test_params_enforce_the_stability_conditions():
    with pytest.raises(ValueError, match="k_rho > 0"):
        PolarParams(k_rho=0.0)
    with pytest.raises(ValueError, match="k_beta < 0"):
        PolarParams(k_beta=0.5)
    with pytest.raises(ValueError, match="k_alpha - k_rho > 0"):
        PolarParams(k_rho=2.0, k_alpha=2.0)
    with pytest.raises(ValueError, match="v_max"):
        PolarParams(v_max=0.0)
    with pytest.raises(ValueError, match="k_gamma: unknown parameter"):
        controller_params("polar", {"k_gamma": 1.0}, 0.1)
    assert PolarParams(k_rho=0.5, k_alpha=2.0, k_beta=-0.5).k_rho == 0.5


def test_polar_coordinates_forwards_and_reversed():
    pose = np.array([[-1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    rev = np.array([False, False, False, True])
    rho, alpha, beta = polar_coordinates(pose, rev)
    assert rho == pytest.approx([1.0, 2.0, 1.0, 1.0])
    # Facing the goal; goal on the left; goal behind (α = π); same, seen from the back.
    assert alpha == pytest.approx([0.0, np.pi / 2, np.pi, 0.0])
    assert beta == pytest.approx(wrap_angle(-pose[:, 2] - alpha))


def test_drives_straight_at_a_goal_ahead_and_reverses_to_one_behind():
    ctrl = Polar()
    z = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    ctrl.reset(Observation.first(z))
    u = ctrl.step(Observation.first(z))
    assert u[0] == pytest.approx([ctrl.params.k_rho, 0.0])
    assert u[1] == pytest.approx([-ctrl.params.k_rho, 0.0])
    assert list(ctrl.signals()["reversing"]) == [False, True]


def test_converges_from_a_grid_of_starts_forwards_and_in_reverse():
    ctrl = Polar()
    t_conv, z, _, _ = close_loop(ctrl, grid_starts())
    reversing = ctrl.signals()["reversing"]
    assert not np.isnan(t_conv).any(), grid_starts()[np.isnan(t_conv)]
    assert 0 < reversing.sum() < len(reversing)  # both directions were exercised
    assert np.abs(z).max() < 1e-3  # y too: it is a full pose controller


def test_converges_from_the_thesis_sweep_by_reversing():
    """Every sweep start faces away from the goal (α = π), so every run backs in."""
    phi = np.deg2rad(np.arange(0.0, 180.1, 5.0))
    z0 = np.stack([np.cos(phi), np.sin(phi), wrap_angle(phi)], axis=1)
    ctrl = Polar()
    t_conv, _, _, _ = close_loop(ctrl, z0)
    assert ctrl.signals()["reversing"].all()
    assert not np.isnan(t_conv).any()
    assert t_conv.max() < 30.0  # measured: at most 14.6 s on the full 1801-start sweep


def test_saturation_bounds_the_inputs_and_keeps_convergence():
    ctrl = Polar(PolarParams(v_max=0.3, omega_max=0.5))
    t_conv, _, v_max, w_max = close_loop(ctrl, grid_starts())
    assert v_max <= 0.3 + 1e-12 and w_max <= 0.5 + 1e-12
    assert not np.isnan(t_conv).any()


def test_goal_switch_decides_the_direction_again():
    ctrl = Polar()
    z = np.array([[-1.0, 0.0, 0.0]])
    ctrl.reset(Observation.first(z))
    ctrl.step(Observation.first(z))
    assert not ctrl.signals()["reversing"][0]
    behind = np.array([[1.0, 0.0, 0.0]])  # new goal frame: the goal is now behind
    ctrl.step(Observation(pose=behind, goal_changed=np.array([False])))
    assert not ctrl.signals()["reversing"][0]  # kept without a goal switch
    u = ctrl.step(Observation(pose=behind, goal_changed=np.array([True])))
    assert ctrl.signals()["reversing"][0]
    assert u[0, 0] < 0


def test_at_the_goal_it_stands_still():
    ctrl = Polar()
    z = np.zeros((1, 3))
    ctrl.reset(Observation.first(z))
    assert ctrl.step(Observation.first(z)) == pytest.approx(np.zeros((1, 2)))
    s = ctrl.signals()
    assert tuple(s) == tuple(spec.name for spec in Polar.signal_specs)
    assert s["rho"][0] == 0.0


def test_goal_region_stops_the_spin_that_noise_causes_at_the_goal():
    """At ρ → 0 the polar angle is undefined: noisy poses at the goal make the pure law
    spin; ``rho_stop`` holds the position and only settles θ."""
    from haic_mj.controllers.base import Observation as Obs
    from haic_mj.controllers.polar import Polar, PolarParams

    rng = np.random.default_rng(0)
    noisy = [rng.normal(0.0, 1e-3, (1, 3)) for _ in range(50)]
    for params, bound in ((PolarParams(), None), (PolarParams(rho_stop=0.01), 0.02)):
        ctrl = Polar(params)
        ctrl.reset(Obs.first(noisy[0]))
        w = [abs(ctrl.step(Obs(o, np.zeros(1, bool)))[0, 1]) for o in noisy]
        if bound is None:
            assert max(w) > 1.0  # the pure law spins on noise
        else:
            assert max(w) < bound
