"""The scenario key ``design``: a space-filling design expanded into variants, as ``grid`` is."""

from __future__ import annotations

import copy

import pytest

from haic_mj import SCENARIO_DIR
from haic_mj.scenario import ScenarioError, from_mapping, load_scenario

SEARCH = SCENARIO_DIR / "thesis_calibration_search.yaml"

#: The smallest design: the unicycle, one HAIC, three keys (one of them integer).
BASE = {
    "description": "a small design",
    "plant": {"type": "unicycle"},
    "controllers": [{"type": "haic", "label": "haic"}],
    "starts": {"type": "poses", "poses": [[0.5, 0.5, 0.5]]},
    "stop": {"rule": "duration", "timeout": 2},
    "disturbances": [{"type": "sensor"}],
    "record": {"enabled": False},
    "design": {
        "type": "sobol",
        "points": 8,
        "seed": 7,
        "keys": {
            "sensor.sigma_xy": [1e-6, 4e-6],
            "plant.substeps": [1, 4],
            "disturbances.0.latency": [0, 2],
        },
    },
}


def scenario(**design):
    raw = copy.deepcopy(BASE)
    raw["design"].update(design)
    return from_mapping(raw)


def test_same_seed_gives_bitwise_the_same_variants_another_seed_others():
    a, b, c = scenario(), scenario(), scenario(seed=8)
    assert [v.name for v in a.variants] == [v.name for v in b.variants]
    assert [v.point for v in a.variants] == [v.point for v in b.variants]
    assert [v.point for v in a.variants] != [v.point for v in c.variants]
    lhs = scenario(type="lhs", points=5)
    assert len(lhs.variants) == 5
    assert [v.point for v in lhs.variants] == [
        v.point for v in scenario(type="lhs", points=5).variants
    ]


def test_each_variant_runs_and_names_its_values():
    sc = scenario()
    assert len(sc.variants) == 8 and len({v.name for v in sc.variants}) == 8
    for v in sc.variants:
        values = dict(v.point)
        xy, steps, latency = (values[k] for k in BASE["design"]["keys"])
        assert v.sensor.sigma_xy == xy and 1e-6 <= xy <= 4e-6
        assert v.plant.substeps == steps and v.disturbances[0].latency == latency
        assert v.name == f"haic sigma_xy={xy:g} substeps={steps} latency={latency:g}"
        assert float(f"{xy:.4g}") == xy  # rounded to 4 digits: the name is the value run


def test_a_sobol_prefix_is_the_smaller_design():
    """A pilot (``--set design.points=8``) runs the first points of the full search."""
    small, big = scenario(points=8), scenario(points=32)
    assert [v.point for v in small.variants] == [v.point for v in big.variants[:8]]


def test_integer_keys_are_rounded_to_whole_numbers():
    sc = scenario(points=32)
    steps = [dict(v.point)["plant.substeps"] for v in sc.variants]
    assert all(type(s) is int for s in steps) and set(steps) == {1, 2, 3, 4}
    latencies = [dict(v.point)["disturbances.0.latency"] for v in sc.variants]
    assert any(not float(x).is_integer() for x in latencies)  # a float key is not rounded


@pytest.mark.parametrize(
    ("design", "needle"),
    [
        ({"points": 12}, "power of 2 points (got 12; 8 or 16)"),
        ({"points": 5000}, "design.points"),
        ({"keys": {"sensor.sigma_xy": [2e-6, 1e-6]}}, "needs low <= high"),
        ({"keys": {"sensor.sigma_xy": [0, 2]}}, "design.keys.sensor.sigma_xy: its high end 2:"),
        ({"keys": {"plant.substeps": [0, 3]}}, "design.keys.plant.substeps: its low end 0:"),
        ({"keys": {"plant.nothing": [0, 1]}}, "unknown design key 'plant.nothing'"),
        ({"keys": {"disturbances.3.latency": [0, 1]}}, "disturbances has no entry 3"),
        ({"keys": {"disturbances.0.latency": [-1, 1]}}, "its low end -1"),
    ],
)
def test_bad_designs_are_one_line_errors_at_the_key(design, needle):
    with pytest.raises(ScenarioError) as err:
        scenario(**design)
    text = str(err.value)
    assert needle in text and "\n" not in text, text


def test_a_key_set_elsewhere_is_refused():
    raw = copy.deepcopy(BASE)
    raw["sensor"] = {"sigma_xy": 1e-6}
    with pytest.raises(ScenarioError, match=r"also set in sensor .* not both"):
        from_mapping(raw)
    raw = copy.deepcopy(BASE)
    raw["grid"] = {"sensor.sigma_xy": [1e-6]}
    with pytest.raises(ScenarioError, match="also varied by the scenario's grid"):
        from_mapping(raw)


def test_grid_and_design_are_crossed():
    raw = copy.deepcopy(BASE)
    raw["grid"] = {"sensor.sigma_theta": [1e-6, 2e-6]}
    sc = from_mapping(raw)
    assert len(sc.variants) == 16  # the grid outside, the design inside
    assert [v.sensor.sigma_theta for v in sc.variants[:9]] == [1e-6] * 8 + [2e-6]
    assert [v.point[1:] for v in sc.variants[8:]] == [v.point for v in scenario().variants]


def test_the_resolved_scenario_rebuilds_the_same_variants():
    """summary.json's scenario leaves the design's keys to the design, so the report
    rebuilds every variant; without a design it is as before the key existed."""
    sc = scenario()
    again = from_mapping(sc.resolved())
    assert [v.point for v in again.variants] == [v.point for v in sc.variants]
    raw = copy.deepcopy(BASE)
    del raw["design"]
    assert "design" not in from_mapping(raw).resolved()


def test_the_shipped_search_and_its_pilot_cut():
    sc = load_scenario(SEARCH)
    assert sc.model.design.points == 256 and sc.model.laps == 1 and sc.model.repeats == 3
    assert len(sc.variants) == 2 * 256
    keys = set(sc.model.design.keys)
    assert {"plant.wheel_frictionloss", "plant.wheel_imbalance", "plant.caster_friction",
            "disturbances.0.latency", "sensor.sigma_xy", "plant.wheel_servo_tau",
            "plant.wheel_speed_resolution"} == keys  # fmt: skip
    pilot = load_scenario(SEARCH, ["design.points=8"])
    assert [v.name for v in pilot.variants] == [v.name for v in sc.variants[:16]]
    # a point's two ε side by side, so a run cut short leaves whole points
    assert [v.point for v in sc.variants[::2]] == [v.point for v in sc.variants[1::2]]
    assert [float(v.params.eps) for v in sc.variants[:4]] == [0.05, 0.005, 0.05, 0.005]


def test_set_addresses_a_design_key_whole_new_or_existing():
    """``--set design.keys.plant.caster_friction=[0, 0.1]``: the dotted rest is one key, as
    after ``grid`` (it was split into plant → caster_friction and refused)."""
    narrowed = load_scenario(
        SEARCH, ["design.points=8", "design.keys.sensor.sigma_xy=[1e-6, 2e-6]"]
    )
    assert narrowed.model.design.keys["sensor.sigma_xy"] == (1e-6, 2e-6)
    added = load_scenario(SEARCH, ["design.points=8", "design.keys.plant.tire_friction=[0.5, 1]"])
    assert added.model.design.keys["plant.tire_friction"] == (0.5, 1)
    assert all(0.5 <= v.plant.tire_friction <= 1 for v in added.variants)
