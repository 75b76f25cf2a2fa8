"""Real-time iteration for the MPC: a fixed number of SQP iterations a period, against IPOPT.

Issue 23 asked for an MPC step of at most 0.3 ms with the same outcomes (compare.yaml: J
within 0.1 %, every converged start still converges). An interior-point solve from a warm
start takes 8-9 iterations (docs/mpc-deployable.md), so 0.3 ms would need a scheme that
stops early: real-time iteration, one (or a few) SQP steps a period from the shifted
previous solution, primal and dual. This script measures what that does to the outcomes,
with CasADi's ``sqpmethod`` (exact Hessian, eigen-clip convexification; the QP solver
``--qp``) held to ``--iterations`` iterations and every step's result taken as the plan,
on compare.yaml's 37 starts of the ideal unicycle, paired per start with ``mpc`` (IPOPT,
solved to 1e-8) in the same run. It prints the converged counts, the relative change of
J per start and the per-step controller time from timing.csv (the same machine, the same
run). The MPC's code is not changed: the variant is a subclass, registered for this run,
whose solver is built as ``sqpmethod``.

Usage: ``python benchmarks/mpc_rti.py [--qp qrqp] [--iterations 1]`` (1-2 minutes)
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import casadi as ca
import numpy as np
from _bench import fresh_out

import haic_mj
from haic_mj import registry
from haic_mj.controllers import mpc


def rti_class(qp: str, iterations: int) -> type[mpc.MPC]:
    """``mpc``, its NLP solved by ``iterations`` SQP steps with ``qp``, each result kept."""
    nlpsol = ca.nlpsol

    def sqp(name, _solver, nlp, _opts):
        opts = {"qpsol": qp, "max_iter": iterations, "print_header": False,
                "print_iteration": False, "print_status": False, "print_time": False,
                "error_on_fail": False, "convexify_strategy": "eigen-clip",
                "qpsol_options": {"error_on_fail": False}}  # fmt: skip
        if qp == "qrqp":
            opts["qpsol_options"].update({"print_iter": False, "print_header": False})
        return nlpsol(name, "sqpmethod", nlp, opts)

    class RealTimeIteration(mpc.MPC):
        def __init__(self, params=None):
            mpc.ca.nlpsol = sqp  # the constructor builds its solver through it
            try:
                super().__init__(params)
            finally:
                mpc.ca.nlpsol = nlpsol

        def _solve(self, b, z, Zg, Ug):
            sol, status, iters = super()._solve(b, z, Zg, Ug)
            if sol is not None and np.all(np.isfinite(sol["x"])):
                status = 0  # an early stop is the scheme, not a failure
            return sol, status, iters

    return RealTimeIteration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--qp", default="qrqp", help="sqpmethod's QP solver (qrqp, osqp, daqp)")
    ap.add_argument("--iterations", type=int, default=1, help="SQP iterations a period")
    args = ap.parse_args()
    registry.register("controllers", "mpc_rti", rti_class(args.qp, args.iterations))
    sc = haic_mj.load("compare", ["controllers=[{type: mpc}, {type: mpc_rti}]",
                                  "report.primary=null"])  # fmt: skip
    out = Path(fresh_out())
    haic_mj.run(sc, out=out, workers=1)
    by: dict[str, dict[int, dict]] = {}
    for r in csv.DictReader(open(out / "runs.csv")):
        by.setdefault(r["variant"], {})[int(r["run"])] = r
    ipopt, rti = by["mpc"], by["mpc_rti"]
    conv = [k for k in ipopt if ipopt[k]["converged"] == "true"]
    lost = [k for k in conv if rti[k]["converged"] != "true"]
    dJ = np.array([float(rti[k]["J"]) / float(ipopt[k]["J"]) - 1 for k in sorted(ipopt)])
    dt = [abs(float(rti[k]["t_conv"]) - float(ipopt[k]["t_conv"])) for k in conv if k not in lost]
    print(
        f"real-time iteration, {args.iterations} sqpmethod iteration(s) a period, QP "
        f"{args.qp}, against IPOPT on compare.yaml's {len(ipopt)} starts (results: {out})"
    )
    print(
        f"  converged: IPOPT {len(conv)}, RTI {len(conv) - len(lost)} of those"
        f"{' (lost: starts ' + str(lost) + ')' if lost else ''}"
    )
    print(
        f"  J, RTI / IPOPT - 1: max |.| {np.abs(dJ).max():.2e}, median {np.median(dJ):.2e}; "
        f"within 0.1 % (the goal): {int((np.abs(dJ) <= 1e-3).sum())} of {len(dJ)}"
    )
    print(f"  |t_conv difference|: max {max(dt, default=float('nan')):.1f} s")
    for r in csv.DictReader(open(out / "timing.csv")):
        print(
            f"  {r['variant']}: controller step median {float(r['step_us_median']):.0f} µs "
            f"per robot (p95 {float(r['step_us_p95']):.0f})"
        )


if __name__ == "__main__":
    main()
