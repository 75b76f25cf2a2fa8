"""How many Newton iterations MuJoCo's constraint solver takes per physics step on Cody.

The numerics study (docs/numerics.md) would, second, try fewer solver iterations (the
MJCF allows 100) and a looser tolerance (1e-8). That can only save time if the solver
uses many iterations. This script counts them: it drives the shipped model with a new
random wheel-speed command every 0.1 s (uniform in +-3 rad/s) for 40 s, then holds it
still for 20 s, and prints the mean and the largest count of each part and the share of
steps at or above a cap of 5 and of 20.

Usage: ``python benchmarks/solver_iterations.py [--seed 0] [--tolerance 1e-6] [--timestep 0.004]``
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from haic_mj import constants as C


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tolerance", type=float, help="the solver's tolerance (MJCF: 1e-8)")
    ap.add_argument("--timestep", type=float, help="s (MJCF: 0.002); must divide 0.1")
    args = ap.parse_args()
    m = mujoco.MjModel.from_xml_path(str(C.CODY_SCENE_XML))
    m.opt.tolerance = args.tolerance or m.opt.tolerance
    m.opt.timestep = args.timestep or m.opt.timestep
    d = mujoco.MjData(m)
    per_period = round(0.1 / m.opt.timestep)
    rng = np.random.default_rng(args.seed)
    drive, hold = round(40 / m.opt.timestep), round(20 / m.opt.timestep)
    counts = []
    for k in range(drive + hold):
        if k % per_period == 0:
            d.ctrl[:] = rng.uniform(-3, 3, m.nu) if k < drive else 0.0
        mujoco.mj_step(m, d)
        counts.append(int(d.solver_niter[0]))
    n = np.array(counts)
    print(f"timestep {m.opt.timestep:g} s, solver iterations allowed {m.opt.iterations}, "
          f"tolerance {m.opt.tolerance:g}")  # fmt: skip
    for label, part in (("driving", n[:drive]), ("held still", n[drive:])):
        print(f"{label}: mean {part.mean():.2f}, max {part.max()} iterations per step")
    for cap in (5, 20):
        print(f"steps at >= {cap} iterations: {100 * (n >= cap).mean():.2f} %")


if __name__ == "__main__":
    main()
