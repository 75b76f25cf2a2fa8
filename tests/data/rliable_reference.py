"""Writes rliable_reference.json: rliable's aggregate views on fixed data, for tests/test_stats.py.

rliable is not a dependency of haic-mj: rliable 1.2.0 needs arch, statsmodels, pandas and
seaborn (about 170 MB beyond numpy, scipy and matplotlib), and in a fresh environment
today it does not import (arch 7.2 against pandas 3: ``TypeError: deprecate_kwarg()``).
So its values were computed once, in a throwaway environment, and stored:

    python3 -m venv /tmp/rl && /tmp/rl/bin/pip install rliable 'pandas<3'
    /tmp/rl/bin/python tests/data/rliable_reference.py

The data are stored beside the values, so the test does not depend on a generator.
"""

from __future__ import annotations

import importlib.metadata
import json
from pathlib import Path

import numpy as np
from rliable import library as rly
from rliable import metrics

#: rliable's own bootstrap, twice the report's 2000 resamples, so that the reference's own
#: Monte-Carlo error is small beside the test's tolerance.
REPS = 4000


def main() -> None:
    rng = np.random.default_rng(3)
    np.random.seed(0)  # noqa: NPY002 (rliable's bootstraps draw from numpy's global state)
    # runs x tasks, as rliable takes them: success (1/0), unequal runs, and a scored case
    # with ties (values rounded to 0.1).
    x = (rng.random((10, 8)) < np.linspace(0.2, 0.9, 8)).astype(float)
    y = (rng.random((12, 8)) < 0.5).astype(float)
    xs = np.round(rng.normal(0.2, 1.0, (9, 5)), 1)
    ys = np.round(rng.normal(0.0, 1.0, (7, 5)), 1)
    taus = [0.0, 0.25, 0.5, 0.7, 0.9, 1.0]
    out = {
        "rliable": importlib.metadata.version("rliable"),
        "reps": REPS,
        "success": {"x": x.tolist(), "y": y.tolist()},
        "scored": {"x": xs.tolist(), "y": ys.tolist()},
        "taus": taus,
    }
    for name, (a, b) in (("success", (x, y)), ("scored", (xs, ys))):
        point, ci = rly.get_interval_estimates(
            {"xy": [a, b]},
            lambda a, b: np.array([metrics.probability_of_improvement(a, b)]),
            reps=REPS,
            random_state=np.random.RandomState(0),
        )
        out[name]["poi"] = float(point["xy"][0])
        out[name]["poi_ci"] = [float(ci["xy"][0][0]), float(ci["xy"][1][0])]
    # The profile of average scores (fraction of tasks whose mean is above tau); rliable
    # counts > tau, haic-mj >= tau, so rliable is asked just below each tau.
    profile, band = rly.create_performance_profile(
        {"x": x}, np.array(taus) - 1e-9, use_score_distribution=False, reps=REPS
    )
    out["profile"] = {"point": profile["x"].tolist(), "lo": band["x"][0].tolist(),
                      "hi": band["x"][1].tolist()}  # fmt: skip
    path = Path(__file__).with_suffix(".json")
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
