"""TinyMPC on the benchmark's axis problem; run in its own venv (tinympc pins old numpy/scipy).

Prints JSON: {"median_us": ..., "solves": ...}. Arguments: the problem as JSON on stdin.
"""

import json
import sys
import time

import numpy as np
import tinympc


def main() -> None:
    p = json.load(sys.stdin)
    A, B = np.array(p["A"]), np.array(p["B"])
    prob = tinympc.TinyMPC()
    prob.setup(
        A,
        B,
        np.diag(p["Q"]),
        np.diag(p["R"]),
        p["N"],
        rho=p["rho"],
        max_iter=p["max_iter"],
        u_min=np.array([-p["u_max"]]),
        u_max=np.array([p["u_max"]]),
    )
    prob.set_x_ref(np.array(p["x_ref"]))
    times = []
    for x0 in p["states"]:
        prob.set_x0(np.array(x0, dtype=float))
        t0 = time.perf_counter()
        sol = prob.solve()
        times.append(time.perf_counter() - t0)
        assert np.all(np.isfinite(sol["controls"]))
    print(json.dumps({"median_us": float(np.median(times) * 1e6), "solves": len(times)}))


if __name__ == "__main__":
    main()
