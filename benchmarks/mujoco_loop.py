"""Speed of the MuJoCo closed loop (issue: MuJoCo arena), measured in this one process.

* bare ``mj_step`` on the Cody scene with constant wheel commands: physics steps/s;
* the full closed loop of the runner (sensor + HAIC + frames + metrics + MuJoCo plant,
  recording off) on one lap of the arena: physics steps/s, and its share of bare;
* the real-time factor of that loop on one core (simulated s per wall s);
* the wall time of ``haic-mj run thesis_arena --workers 2`` (the whole 10-lap scenario).

Usage: ``python benchmarks/mujoco_loop.py [--no-arena]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import mujoco
import numpy as np
from _bench import fresh_out

from haic_mj import SCENARIO_DIR, constants
from haic_mj.runner import simulate_batch
from haic_mj.scenario import load_scenario


def bare_steps_per_s(seconds: float = 20.0) -> float:
    m = mujoco.MjModel.from_xml_path(str(constants.CODY_SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(constants.HOME_KEY).id)
    d.ctrl[:] = [5.0, 6.0]
    n = round(seconds / m.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - t0)


def loop_steps_per_s() -> tuple[float, float, float]:
    sc = load_scenario(
        SCENARIO_DIR / "thesis_arena.yaml",
        ["laps=1", "record.enabled=false", "controllers=[{type: haic, params: {eps: 0.05}}]"],
    )
    t0 = time.perf_counter()
    res = simulate_batch(sc, 0, np.array([0]))
    wall = time.perf_counter() - t0
    periods = sum(r["steps"] for r in res.rows)
    sim_s = periods * sc.model.dt
    physics_steps = periods * round(sc.model.dt / 0.002)
    return physics_steps / wall, sim_s / wall, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-arena", action="store_true", help="skip the 10-lap scenario")
    args = ap.parse_args()
    bare = bare_steps_per_s()
    loop, rtf, wall = loop_steps_per_s()
    print(f"bare mj_step:                 {bare:10.0f} physics steps/s")
    print(f"closed loop (HAIC, 1 lap):    {loop:10.0f} physics steps/s "
          f"= {100 * loop / bare:.1f} % of bare (goal >= 90 %)")  # fmt: skip
    print(f"real-time factor, one core:   {rtf:10.1f} x  ({wall:.2f} s wall for one lap)")
    if not args.no_arena:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "haic_mj.cli", "run", "thesis_arena", "--workers", "2",
             "--quiet", "--out", fresh_out()],
            check=True,
        )  # fmt: skip
        print(f"haic-mj run thesis_arena --workers 2: {time.perf_counter() - t0:.1f} s "
              "(goal < 60 s)")  # fmt: skip


if __name__ == "__main__":
    main()
