"""What ``--rerun save`` costs: wall time with and without it, and .rrd size per simulated minute.

Runs ``haic-mj run SCENARIO`` as a user would (a fresh interpreter each time, start-up
included), alternating plain and ``--rerun save`` so that both see the same machine load,
and prints the medians and the best times (on a shared machine the best is the fairer
estimate: load only ever adds time), the overhead in percent (goal: at most 10 %), the size of
``recording.rrd`` and that size per simulated minute of the runs it holds. It also checks
that runs.csv is byte-identical with and without the recording.

Usage::

    python benchmarks/rerun_overhead.py                      # thesis_arena (else thesis_noise)
    python benchmarks/rerun_overhead.py scenarios/thesis_noise.yaml --repeats 5
    python benchmarks/rerun_overhead.py thesis_arena --set laps=2 --workers 4
    python benchmarks/rerun_overhead.py --contacts           # and --rerun-contacts beside them

This is a benchmark, not a test: it prints numbers measured in this run.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from haic_mj.record import read_runs  # noqa: E402
from haic_mj.scenario import load_scenario  # noqa: E402
from haic_mj.viz import parse_run_spec  # noqa: E402


def default_scenario() -> str:
    """The arena scenario when it exists (the issue's target), else the noise study."""
    arena = REPO / "scenarios" / "thesis_arena.yaml"
    return str(arena if arena.exists() else REPO / "scenarios" / "thesis_noise.yaml")


def run_once(args: list[str], out: Path) -> float:
    """Wall time (s) of one ``haic-mj run``; raises if it fails."""
    again = ["--overwrite"] if out.exists() else []  # repeats replace their own results
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "haic_mj.cli", "run", *args, "--out", str(out), "--quiet", *again],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"haic-mj run failed ({proc.returncode}): {proc.stderr.strip()}")
    return wall


def simulated_minutes(out: Path, scenario, rerun_runs: str | None) -> float:
    """Simulated minutes of the runs that have a subtree in the recording."""
    picked, _ = parse_run_spec(rerun_runs, len(scenario.start_poses()))
    picked = {int(r) for r in picked}
    steps = sum(r["steps"] for r in read_runs(out) if r["run"] in picked)
    return steps * scenario.model.dt / 60.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default=default_scenario())
    p.add_argument("--repeats", type=int, default=3, help="runs of each mode (default 3)")
    p.add_argument("--workers", type=int, default=None, help="passed to haic-mj run")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--rerun-runs", default=None, help="passed to haic-mj run")
    p.add_argument("--contacts", action="store_true", help="also time --rerun-contacts")
    a = p.parse_args()

    common = [a.scenario] + [x for o in a.overrides for x in ("--set", o)]
    if a.workers is not None:
        common += ["--workers", str(a.workers)]
    rerun = ["--rerun", "save"] + (["--rerun-runs", a.rerun_runs] if a.rerun_runs else [])
    scenario = load_scenario(
        a.scenario if Path(a.scenario).exists() else REPO / "scenarios" / f"{a.scenario}.yaml",
        a.overrides,
    )
    plain_s, rerun_s, contact_s = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        plain_dir, rerun_dir = Path(tmp) / "plain", Path(tmp) / "rerun"
        contact_dir = Path(tmp) / "contacts"
        for i in range(a.repeats):
            plain_s.append(run_once(common, plain_dir))
            rerun_s.append(run_once(common + rerun, rerun_dir))
            line = f"  repeat {i + 1}: plain {plain_s[-1]:.2f} s, --rerun save {rerun_s[-1]:.2f} s"
            if a.contacts:
                contact_s.append(run_once(common + rerun + ["--rerun-contacts"], contact_dir))
                line += f", with --rerun-contacts {contact_s[-1]:.2f} s"
            print(line)
        same = (plain_dir / "runs.csv").read_bytes() == (rerun_dir / "runs.csv").read_bytes()
        if a.contacts:
            same &= (plain_dir / "runs.csv").read_bytes() == (contact_dir / "runs.csv").read_bytes()
            contact_size = (contact_dir / "recording.rrd").stat().st_size
        size = (rerun_dir / "recording.rrd").stat().st_size
        minutes = simulated_minutes(rerun_dir, scenario, a.rerun_runs)
    p_med, r_med = statistics.median(plain_s), statistics.median(rerun_s)
    p_min, r_min = min(plain_s), min(rerun_s)
    print(f"scenario: {a.scenario} {' '.join(a.overrides)}".rstrip())
    print(f"wall time, median of {a.repeats}: plain {p_med:.2f} s, --rerun save {r_med:.2f} s "
          f"(best: {p_min:.2f} s, {r_min:.2f} s)")  # fmt: skip
    print(f"overhead: {100 * (r_med - p_med) / p_med:+.1f} % of the median, "
          f"{100 * (r_min - p_min) / p_min:+.1f} % of the best (goal <= 10 %)")  # fmt: skip
    if a.contacts:
        c_med, c_min = statistics.median(contact_s), min(contact_s)
        print(f"--rerun-contacts: median {c_med:.2f} s, best {c_min:.2f} s: "
              f"{100 * (c_med - p_med) / p_med:+.1f} % of the plain median, "
              f"{100 * (c_min - p_min) / p_min:+.1f} % of the best; recording.rrd "
              f"{contact_size / 1e6:.2f} MB")  # fmt: skip
    print(f"recording.rrd: {size / 1e6:.2f} MB for {minutes:.1f} simulated run-minutes "
          f"= {size / 1e6 / max(minutes, 1e-9):.3f} MB per simulated minute")  # fmt: skip
    print(f"runs.csv identical with and without the recording: {same}")
    if not same:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
