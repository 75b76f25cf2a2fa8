import numpy as np
import pytest

from haic_mj.metrics import AttemptMetrics, is_converged, stage_cost
from haic_mj.runner.rng import run_rng
from haic_mj.sensors.faults import SensorFaults
from haic_mj.sensors.pose import PoseSensor
from haic_mj.sensors.stream import BLOCK, BlockStream


def test_noise_has_the_set_variance_and_zero_mean():
    s = PoseSensor(1e-3, [run_rng(0, r) for r in range(4)])
    draws = np.stack([s.observe(np.zeros((4, 3))) for _ in range(5000)])
    assert draws[..., :2].var() == pytest.approx(1e-3, rel=0.05)
    assert abs(draws.mean()) < 3 * np.sqrt(1e-3 / draws.size) * 3


def test_noise_of_a_run_does_not_depend_on_its_batch():
    alone = PoseSensor(1e-4, [run_rng(7, 5)])
    batch = PoseSensor(1e-4, [run_rng(7, r) for r in (2, 5, 9)])
    for _ in range(BLOCK + 10):  # crosses a block refill
        a = alone.observe(np.zeros((1, 3)))
        b = batch.observe(np.zeros((3, 3)))
        assert np.array_equal(a[0], b[1])


def test_zero_noise_is_the_true_pose():
    s = PoseSensor(0.0, [run_rng(0, 0)])
    z = np.array([[0.1, 0.2, 0.3]])
    assert np.array_equal(s.observe(z), z)


@pytest.mark.parametrize("draw", [np.random.Generator.random, np.random.Generator.standard_normal])
def test_block_stream_is_each_runs_own_generator_in_whole_blocks(draw):
    stream = BlockStream([run_rng(3, r) for r in range(2)], 4, draw)
    got = np.stack([stream.next().copy() for _ in range(BLOCK + 1)], axis=1)
    want = []
    for r in range(2):
        rng = run_rng(3, r)
        want.append(np.concatenate([draw(rng, (BLOCK, 4)), draw(rng, (BLOCK, 4))[:1]]))
    assert np.array_equal(got, np.stack(want))


def test_sensor_faults_are_still_importable_from_disturbances():
    from haic_mj.disturbances import SensorFaults as Old

    assert Old is SensorFaults


def test_stage_cost_is_4_3():
    z = np.array([[1.0, 2.0, np.pi]])
    u = np.array([[0.5, -2.0]])
    c_xy, c_th, c_u = stage_cost(z, u)
    assert (c_xy[0], c_th[0], c_u[0]) == pytest.approx((5.0, 1.0, 4.25))


def test_convergence_rule_leaves_y_out_unless_asked():
    z = np.array([[0.0, 0.5, 0.0], [0.002, 0.0, 0.0], [0.0, 0.0, 0.0]])
    u = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.002]])
    assert is_converged(z, u, 1e-3).tolist() == [True, False, False]
    assert is_converged(z, u, 1e-3, y_tol=0.1).tolist() == [False, False, False]


def test_cost_sums_to_the_convergence_step():
    m = AttemptMetrics(1, 1e-3, 0.01)
    zs = [[1.0, 0, 0], [0.5, 0, 0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.0]]
    for z in zs:
        m.update(np.array([True]), np.array([z]), np.zeros((1, 2)))
    assert m.N[0] == 2  # first period with |x|, |θ|, |v|, |ω| < 1e-3 (y is left out)
    assert m.J[0] == pytest.approx(1.0 + 0.25 + 0.04)
    assert m.c_N[0] == pytest.approx(0.04)
    assert np.allclose(m.z_N[0], [0.0, 0.2, 0.0])
