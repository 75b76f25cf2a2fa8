"""The Python API (haic_mj.api, re-exported as haic_mj.*) and the README's code, run as written.

``load`` takes a shipped name, a file or a dict; ``run`` writes the same results directory
as ``haic-mj run`` (byte-identical runs.csv), resumes an interrupted one, and refuses to
replace what is not haic-mj results; ``read`` gives runs as rows and series as arrays.
The README's "Python API" and "Write your own controller" sections are extracted and
executed, so the documented code cannot drift from the package.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import haic_mj
from haic_mj import record
from haic_mj.scenario import ScenarioError
from tests.conftest import REPO, run_cli

#: A small, fast scenario as a mapping: two controllers, two starts.
SMALL = {
    "description": "two controllers, two starts",
    "plant": {"type": "unicycle"},
    "controllers": [{"type": "polar"}, {"type": "haic", "params": {"eps": 0.01}}],
    "starts": {"type": "poses", "poses": [[1, 0.5, 0], (-0.5, 1.0, np.float64(1.0))]},
    "stop": {"rule": "converged", "timeout": 30},
}


def test_the_api_is_reexported_from_the_package():
    assert haic_mj.load is haic_mj.api.load
    assert haic_mj.run is haic_mj.api.run and haic_mj.read is haic_mj.api.read
    assert haic_mj.Results is haic_mj.api.Results
    with pytest.raises(AttributeError):
        _ = haic_mj.no_such_name


def test_load_by_name_file_or_mapping():
    by_name = haic_mj.load("aic_limit", ["stop.timeout=20"])
    by_file = haic_mj.load(haic_mj.SCENARIO_DIR / "aic_limit.yaml", ["stop.timeout=20"])
    assert by_name.resolved() == by_file.resolved()
    assert by_name.model.stop.timeout == 20
    assert haic_mj.load(by_name) is by_name
    sc = haic_mj.load(SMALL, ["stop.timeout=10"])
    assert [v.name for v in sc.variants] == ["polar", "haic"]
    assert sc.model.stop.timeout == 10 and SMALL["stop"]["timeout"] == 30  # not mutated
    assert sc.raw["starts"]["poses"][1] == [-0.5, 1.0, 1.0]  # plain YAML types


def test_load_errors_name_the_source_and_key():
    with pytest.raises(ScenarioError, match=r"^<mapping>: controllers\[0\]\.params"):
        haic_mj.load({**SMALL, "controllers": [{"type": "polar", "params": {"k_x": 1}}]})
    with pytest.raises(ScenarioError, match="no such scenario file"):
        haic_mj.load("no_such_scenario")
    with pytest.raises(TypeError, match="list"):
        haic_mj.load("aic_limit", "stop.timeout=20")


def test_load_bounds_a_mapping_as_it_bounds_a_file():
    deep: dict = {}
    node = deep
    for _ in range(100):
        node["x"] = {}
        node = node["x"]
    with pytest.raises(ScenarioError, match=r"^<mapping>: nested deeper than"):
        haic_mj.load({"description": "deep", "extra": deep})
    cyclic: dict = {"description": "cycle"}
    cyclic["self"] = cyclic
    with pytest.raises(ScenarioError, match=r"^<mapping>: nested deeper than"):
        haic_mj.load(cyclic)
    with pytest.raises(ScenarioError, match=r"^<mapping>: more than"):
        haic_mj.load({"description": "big", "goals": [[0, 0, 0]] * 40_000})


def test_run_writes_what_the_cli_writes_and_reads_back(tmp_path):
    res = haic_mj.run(SMALL, out=tmp_path / "api", workers=1)
    assert isinstance(res, haic_mj.Results) and res.dir == tmp_path / "api" and res.complete
    (tmp_path / "small.yaml").write_text(
        "description: two controllers, two starts\nplant: {type: unicycle}\n"
        "controllers: [{type: polar}, {type: haic, params: {eps: 0.01}}]\n"
        "starts: {type: poses, poses: [[1, 0.5, 0], [-0.5, 1.0, 1.0]]}\n"
        "stop: {rule: converged, timeout: 30}\nname: scenario\n"
    )
    cli = run_cli("run", str(tmp_path / "small.yaml"), "--out", str(tmp_path / "cli"), "--quiet")
    assert cli.returncode == 0, cli.stderr
    assert (tmp_path / "api/runs.csv").read_bytes() == (tmp_path / "cli/runs.csv").read_bytes()

    assert res.runs == record.read_runs(res.dir)
    assert res.variants == ["polar", "haic"]
    assert res.summary["variants"]["polar"]["runs"] == 2
    pose = res.series("polar", "pose")
    assert pose.shape[0] == 2 and pose.shape[2] == 3
    assert np.array_equal(res.series(0, "pose"), pose, equal_nan=True)
    assert res.series_runs("haic").tolist() == [0, 1]
    assert "ctrl.rho" in res.signals("polar") and "ctrl.mu_r" in res.signals("haic")
    again = haic_mj.read(res.dir)
    assert again.runs == res.runs and np.array_equal(
        again.series("haic", "ctrl.n"), res.series("haic", "ctrl.n"), equal_nan=True
    )
    assert again.scenario.resolved() == haic_mj.load(SMALL).resolved()
    with pytest.raises(KeyError, match="recorded:"):
        res.series("polar", "ctrl.nothing")
    with pytest.raises(KeyError, match="variants: polar, haic"):
        res.series("mpc", "pose")


def test_read_refuses_a_directory_without_results(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a results directory"):
        haic_mj.read(tmp_path)


def test_series_without_a_record_says_how_to_get_one(tmp_path):
    res = haic_mj.run({**SMALL, "record": {"enabled": False}}, out=tmp_path / "r", workers=1)
    assert len(res.runs) == 4
    with pytest.raises(FileNotFoundError, match=r"record\.enabled"):
        res.series("polar", "pose")


def test_resume_finishes_an_interrupted_run_to_the_same_bytes(tmp_path):
    sc = haic_mj.load(SMALL)
    whole = haic_mj.run(sc, out=tmp_path / "whole", workers=1)
    # An interrupted run: the directory exists with no batch finished.
    record.ResultsWriter.create(tmp_path / "part", sc)
    assert not haic_mj.read(tmp_path / "part").complete
    done = haic_mj.run(sc, out=tmp_path / "part", workers=1, resume=True)
    assert done.complete
    for name in ("runs.csv", "events.csv"):
        assert (done.dir / name).read_bytes() == (whole.dir / name).read_bytes()
    # A complete directory is returned as it is; resume without a scenario uses its own.
    stamp = (done.dir / "runs.csv").stat().st_mtime_ns
    assert haic_mj.run(None, out=done.dir, resume=True).complete
    assert (done.dir / "runs.csv").stat().st_mtime_ns == stamp
    with pytest.raises(ScenarioError, match="another scenario"):
        haic_mj.run(haic_mj.load(SMALL, ["seed=3"]), out=done.dir, resume=True)
    # Nothing to resume: a fresh run.
    assert haic_mj.run(sc, out=tmp_path / "fresh", workers=1, resume=True).complete


def test_run_refuses_to_replace_what_is_not_results(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    with pytest.raises(ScenarioError, match="not haic-mj results"):
        haic_mj.run(SMALL, out=tmp_path / "mine")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    with pytest.raises(ScenarioError, match="workers"):
        haic_mj.run(SMALL, out=tmp_path / "w", workers=0)


# --- the README's code, run as written ----------------------------------------------------
def _readme_section(title: str) -> str:
    """The README from the heading ``title`` to the next heading of its level or above."""
    level = len(title) - len(title.lstrip("#"))
    lines = (REPO / "README.md").read_text().splitlines()
    start = lines.index(title)
    fenced, out = False, []
    for line in lines[start + 1 :]:
        fenced ^= line.startswith("```")
        heading = line[: len(line) - len(line.lstrip("#"))]
        if not fenced and heading and len(heading) <= level and line[len(heading) :][:1] == " ":
            break
        out.append(line)
    return "\n".join(out) + "\n"


def _blocks(section: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", section, flags=re.DOTALL)


def _env(extra_path: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(extra_path), str(REPO), env.get("PYTHONPATH", "")])
    return env


def _sh(line: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run one README command line: ``VAR=value`` prefixes, ``haic-mj`` as this interpreter."""
    words = shlex.split(line)
    env = _env(cwd)
    while words and re.fullmatch(r"[A-Z_]+=.*", words[0]):
        key, _, value = words.pop(0).partition("=")
        if key == "PYTHONPATH":  # relative to the README's working directory
            value = os.pathsep.join([str(cwd / value), str(REPO)])
        env[key] = value
    assert words[0] == "haic-mj", line
    return subprocess.run([sys.executable, "-m", "haic_mj", *words[1:]], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip


def test_readme_python_api_example_runs(tmp_path):
    (code,) = _blocks(_readme_section("### Python API"), "python")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(tmp_path),
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "aic False" in out.stdout and "haic" in out.stdout
    assert (tmp_path / "results" / "aic_limit" / "record.npz").is_file()


def test_readme_write_your_own_controller_runs(tmp_path):
    section = _readme_section("## Write your own controller")
    (code,) = _blocks(section, "python")
    (scenario,) = _blocks(section, "yaml")
    (commands,) = _blocks(section, "sh")
    assert len(code.splitlines()) <= 40, "the README promises at most 40 lines"
    for block in (code, scenario):
        name = block.splitlines()[0].removeprefix("# ")
        (tmp_path / name).write_text(block)
    outputs = []
    for line in commands.strip().splitlines():
        res = _sh(line, tmp_path)
        assert res.returncode == 0, f"{line}\n{res.stderr}"
        outputs.append(res.stdout)
    results = haic_mj.read(tmp_path / "results" / "mine")
    mine = [r for r in results.runs if r["variant"] == "go to goal"]
    assert len(mine) == 5 and all(r["reached"] for r in mine)  # it really drives there
    assert "go to goal" in outputs[-1]
    rho = results.series("go to goal", "ctrl.rho")
    assert rho.shape[0] == 5 and np.nanmin(rho) < 0.005
    # The bad parameter the README mentions is a one-line error with file and line.
    bad = (tmp_path / "mine.yaml").read_text().replace("k_w: 3.0", "k_x: 1")
    (tmp_path / "bad.yaml").write_text(bad)
    res = _sh("PYTHONPATH=. haic-mj run bad.yaml --quiet", tmp_path)
    assert res.returncode == 2
    assert re.fullmatch(r"haic-mj: error: bad\.yaml:\d+: .*k_x.*allowed: .*k_v.*\n", res.stderr)
