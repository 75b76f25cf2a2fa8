"""The installable package: shipped data found as resources, and the command line around it.

The models and scenarios are top-level folders of the repository that ship inside the
package (``haic_mj/data`` links to them), found with ``importlib.resources`` and never
through the repository's path; the package data globs of pyproject.toml must cover every
file in them, or a wheel would lack it. ``.ci/run`` builds the wheel, installs it in a
fresh environment and runs it from outside the repository; these tests check what can
be checked without building one. Also ``python -m haic_mj``, ``--version``, ``init`` and
``components`` (with an entry-point plugin made up on the spot).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from importlib.resources import files
from pathlib import Path

import pytest
import yaml

import haic_mj
from haic_mj import constants as C
from haic_mj import registry
from haic_mj.scenario import load_scenario
from tests.conftest import REPO, run_cli

SHIPPED = (
    "aic_limit", "arena_deadband", "compare", "numerics_arena", "numerics_suite", "policy_vs_haic",
    "robustness",
    "robustness_frontier",
    "thesis_arena", "thesis_arena_calibrated", "thesis_calibration", "thesis_calibration_search",
    "thesis_noise",
    "thesis_sweep", "tuning_mpc_deployable", "tuning_mpc_deployable_arena", "tuning_polar",
    "tuning_robust_haic", "tuning_robust_haic_small_eps",
)  # fmt: skip


def test_shipped_folders_are_package_resources():
    data = files("haic_mj.data")
    package = Path(haic_mj.__file__).parent
    assert haic_mj.SCENARIO_DIR == data / "scenarios" == package / "data" / "scenarios"
    assert haic_mj.MODEL_DIR == data / "models" and haic_mj.DATA_DIR == package / "data"
    assert C.CODY_SCENE_XML == haic_mj.MODEL_DIR / "cody" / "scene.xml"
    assert C.CODY_SCENE_XML.is_file() and C.CODY_XML.is_file()
    assert sorted(p.stem for p in haic_mj.SCENARIO_DIR.glob("*.yaml")) == list(SHIPPED)


def test_the_data_package_links_to_the_top_level_folders():
    """In a checkout the shipped folders are the repository's own, not copies."""
    for name in ("models", "scenarios"):
        link = REPO / "haic_mj" / "data" / name
        assert link.is_symlink() and os.readlink(link) == f"../../{name}"
        assert link.resolve() == (REPO / name).resolve()


def _package_data() -> list[str]:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    with open(REPO / "pyproject.toml", "rb") as f:
        config = tomllib.load(f)
    return config["tool"]["setuptools"]["package-data"]["haic_mj.data"]


@pytest.mark.parametrize("folder", ["models", "scenarios"])
def test_package_data_covers_every_shipped_file(folder):
    """A file that no glob matches would be missing from the wheel."""
    globs = _package_data()
    tracked = subprocess.run(["git", "ls-files", folder], cwd=REPO, capture_output=True,
                             text=True, check=True).stdout.split()  # fmt: skip
    assert tracked
    missed = [f for f in tracked if not any(_matches(f, g) for g in globs)]
    assert not missed, f"not in the wheel: {missed}"


def _matches(path: str, pattern: str) -> bool:
    """A recursive glob as setuptools reads it: ``**/`` any folders, ``*`` within one name."""
    regex = re.escape(pattern).replace(r"\*\*/", "(?:[^/]+/)*").replace(r"\*", "[^/]*")
    return re.fullmatch(regex, path) is not None


def test_the_glob_reader():
    assert _matches("models/cody/LICENSE", "models/**/LICENSE")
    assert _matches("models/cody/scene.xml", "models/**/*.xml")
    assert _matches("models/a/b/c.xml", "models/**/*.xml")
    assert not _matches("scenarios/x/y.yaml", "scenarios/*.yaml")
    assert not _matches("models/cody/notes.txt", "models/**/*.xml")


def test_every_shipped_scenario_loads():
    for name in SHIPPED:
        assert load_scenario(haic_mj.SCENARIO_DIR / f"{name}.yaml").name == name


def test_python_dash_m_and_version():
    out = subprocess.run([sys.executable, "-m", "haic_mj", "--version"], capture_output=True,
                         text=True, cwd=REPO, timeout=120)  # fmt: skip
    assert out.returncode == 0 and out.stdout.strip() == f"haic-mj {haic_mj.__version__}"
    listed = subprocess.run([sys.executable, "-m", "haic_mj", "list"], capture_output=True,
                            text=True, cwd=REPO, timeout=120)  # fmt: skip
    assert [line.split()[0] for line in listed.stdout.splitlines()] == list(SHIPPED)


def test_list_works_from_any_directory(tmp_path):
    res = run_cli("list", cwd=tmp_path)
    assert res.returncode == 0 and len(res.stdout.splitlines()) == len(SHIPPED)


def test_init_writes_a_commented_starter_that_runs(tmp_path):
    res = run_cli("init", "my.yaml", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "my.yaml").read_text()
    assert text.startswith("# A starter scenario") and "haic-mj run my.yaml" in text
    assert sum(line.lstrip().startswith("#") for line in text.splitlines()) >= 15
    raw = yaml.safe_load(text)
    assert raw["plant"]["type"] == "unicycle"
    # The README's next step: run it (made quicker here: one start, a short timeout).
    quick = ("--set", "starts.phi_step_deg=180", "--set", "stop.timeout=20")
    res = run_cli("run", "my.yaml", "--out", "results/mine", "--workers", "1", "--quiet", *quick,
                  cwd=tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "results" / "mine" / "runs.csv").is_file()


def test_init_never_overwrites(tmp_path):
    (tmp_path / "my.yaml").write_text("mine\n")
    res = run_cli("init", "my.yaml", cwd=tmp_path)
    assert res.returncode == 2 and "exists" in res.stderr and "\n" not in res.stderr.strip()
    assert (tmp_path / "my.yaml").read_text() == "mine\n"
    assert run_cli("init", "my.txt", cwd=tmp_path).returncode == 2
    assert run_cli("init", "no/such/dir.yaml", cwd=tmp_path).returncode == 2
    assert not (tmp_path / "my.txt").exists()


def test_components_lists_every_registered_component_with_parameters():
    res = run_cli("components")
    assert res.returncode == 0, res.stderr
    out = res.stdout
    for kind in registry.KINDS:
        assert f"{kind}:" in out
        for name in registry.names(kind):
            assert f"\n  {name}  [" in out, f"{kind} {name} not listed"
    assert "  haic  [built-in: haic_mj.controllers.haic:HAIC]" in out
    assert "    eps " in out and "= 0.001" in out  # a parameter with its default
    assert "[N·m]" in out  # a unit (the MuJoCo plant's wheel_frictionloss)
    assert "capabilities: caster, drivetrain, friction, push" in out
    assert "requires: push" in out
    only = run_cli("components", "plants").stdout
    assert only.startswith("plants:") and "controllers:" not in only


def test_components_lists_entry_point_plugins(tmp_path):
    """An installed distribution's entry points appear, with the distribution's name."""
    (tmp_path / "toy_plugin.py").write_text(
        "from haic_mj.controllers.polar import Polar\n\n\n"
        "class Toy(Polar):\n    '''A toy: the polar law under another name.'''\n"
    )
    info = tmp_path / "toy_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[haic_mj.controllers]\ntoy = toy_plugin:Toy\n\n"
        "[haic_mj.plants]\nbroken = toy_plugin:Missing\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(REPO)])}
    res = subprocess.run([sys.executable, "-m", "haic_mj", "components"], capture_output=True,
                         text=True, cwd=tmp_path, env=env, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "  toy  [entry point (toy-plugin): toy_plugin:Toy]" in res.stdout
    assert "A toy: the polar law under another name." in res.stdout
    # A plugin that does not import is listed with the reason, not a traceback.
    assert "  broken  [entry point (toy-plugin)]" in res.stdout
    assert "error: plant 'broken'" in res.stdout
