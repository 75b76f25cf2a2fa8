import numpy as np

from haic_mj.plants.unicycle import Unicycle, UnicycleParams


def _fine_rk4(pose, u, T, n=2000):
    """Reference: RK4 on (2-2) with 2000 substeps (local error ~h⁵ ≈ 1e-21)."""
    z = pose.astype(float).copy()
    h = T / n

    def f(z):
        return np.stack([u[:, 0] * np.cos(z[:, 2]), u[:, 0] * np.sin(z[:, 2]), u[:, 1]], 1)

    for _ in range(n):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


def test_exact_arc_matches_fine_integration():
    rng = np.random.default_rng(0)
    pose0 = rng.uniform(-1, 1, (50, 3))
    u = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-3, 3, 50)])
    u[0, 1] = 0.0  # a straight line through the sinc limit
    plant = Unicycle()
    plant.reset(pose0)
    plant.apply(u, 0.1)
    ref = _fine_rk4(pose0, u, 0.1)
    assert np.allclose(plant.pose[:, :2], ref[:, :2], atol=1e-11)
    assert np.allclose(np.sin(plant.pose[:, 2] - ref[:, 2]), 0.0, atol=1e-11)


def test_straight_and_spin():
    plant = Unicycle()
    plant.reset(np.array([[0.0, 0.0, np.pi / 2], [1.0, 1.0, 0.0]]))
    plant.apply(np.array([[0.5, 0.0], [0.0, 1.0]]), 2.0)
    assert np.allclose(plant.pose[0], [0.0, 1.0, np.pi / 2])
    assert np.allclose(plant.pose[1], [1.0, 1.0, 2.0])


def test_substeps_do_not_change_the_arc():
    pose0 = np.array([[0.2, -0.3, 1.0]])
    u = np.array([[0.7, -2.0]])
    a, b = Unicycle(), Unicycle(UnicycleParams(substeps=7))
    for p in (a, b):
        p.reset(pose0)
        p.apply(u, 0.1)
    assert np.allclose(a.pose, b.pose, atol=1e-13)


def test_set_pose_moves_only_masked_runs():
    plant = Unicycle()
    plant.reset(np.zeros((3, 3)))
    target = np.array([[1.0, 2.0, 3.0]] * 3)
    plant.set_pose(np.array([False, True, False]), target)
    assert np.allclose(plant.pose[1], [1.0, 2.0, 3.0])
    assert np.allclose(plant.pose[[0, 2]], 0.0)
