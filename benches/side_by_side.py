"""Side by side, in one run on this machine: one control update of bbmpc (Rust, and through
Python), the cascaded PID, TinyMPC and OSQP on the same axis problem, and a CasADi
minimum-time solve. Prints medians and ratios to bbmpc's Rust update.

    python benches/side_by_side.py [--tinympc-python PATH] [--json]

Peers are optional (``pip install "bbmpc[bench]"`` for OSQP and CasADi). TinyMPC pins old
numpy/scipy, so it runs in its own venv: ``python -m venv .venv-tinympc &&
.venv-tinympc/bin/pip install tinympc`` and pass ``--tinympc-python .venv-tinympc/bin/python``
(the script creates it with ``--make-tinympc-venv``).

The axis problem for the linear MPCs: ``ẍ = a − k·ẋ``, |a| ≤ g·tan(θmax), discretised at
50 ms with a 40-step (2 s) horizon, tracking the target position at rest (Q = diag(10, 1),
R = 0.1). It is the *same* plant as bbmpc's critical axis, but a linear MPC is a different
controller: the comparison is of computational cost per control update, not of behaviour.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import bbmpc
from bbmpc import maneuvers as mv
from bbmpc.pid import PidController
from bbmpc.presets import default_vehicle
from bbmpc.sim import SimConfig, Simulator


def states_of_forward_flight(veh: bbmpc.Vehicle) -> tuple[np.ndarray, np.ndarray]:
    m = mv.get("forward")
    rec = Simulator(veh, SimConfig()).fly(bbmpc.Controller(veh), m, duration=3.0)
    return rec.position, rec.velocity


def median_us(fn, args_list, repeat: int = 3) -> float:
    best = []
    for _ in range(repeat):
        t = []
        for a in args_list:
            t0 = time.perf_counter()
            fn(*a)
            t.append(time.perf_counter() - t0)
        best.append(np.median(t))
    return float(min(best) * 1e6)


def axis_problem(veh: bbmpc.Vehicle, states: np.ndarray) -> dict:
    dt, k = 0.05, veh.drag_rate
    e = math.exp(-k * dt)
    A = [[1.0, (1 - e) / k], [0.0, e]]
    B = [[(dt - (1 - e) / k) / k], [(1 - e) / k]]
    return {
        "A": A,
        "B": B,
        "Q": [10.0, 1.0],
        "R": [0.1],
        "N": 40,
        "rho": 1.0,
        "max_iter": 100,
        "u_max": veh.g * math.tan(veh.max_pitch),
        "x_ref": [2.5, 0.0],
        "states": states.tolist(),
    }


def osqp_solver(p: dict):
    import osqp
    import scipy.sparse as sp

    A, B, N = np.array(p["A"]), np.array(p["B"]), p["N"]
    nx, nu = 2, 1
    Q, R = np.diag(p["Q"]), np.diag(p["R"])
    P = sp.block_diag([sp.kron(sp.eye(N + 1), Q), sp.kron(sp.eye(N), R)], format="csc")
    xr = np.array(p["x_ref"])
    q = np.hstack([np.kron(np.ones(N + 1), -Q @ xr), np.zeros(N * nu)])
    Ax = sp.kron(sp.eye(N + 1), -sp.eye(nx)) + sp.kron(sp.eye(N + 1, k=-1), sp.csc_matrix(A))
    Bu = sp.kron(sp.vstack([sp.csc_matrix((1, N)), sp.eye(N)]), sp.csc_matrix(B))
    Aeq = sp.hstack([Ax, Bu])
    Aineq = sp.hstack([sp.csc_matrix((N * nu, (N + 1) * nx)), sp.eye(N * nu)])
    Acon = sp.vstack([Aeq, Aineq], format="csc")
    x0 = np.zeros(nx)
    leq = np.hstack([-x0, np.zeros(N * nx)])
    lo = np.hstack([leq, -p["u_max"] * np.ones(N * nu)])
    hi = np.hstack([leq, p["u_max"] * np.ones(N * nu)])
    prob = osqp.OSQP()
    prob.setup(P, q, Acon, lo, hi, verbose=False, warm_starting=True, eps_abs=1e-4, eps_rel=1e-4)

    def solve(x0: np.ndarray) -> None:
        lo[:nx] = -x0
        hi[:nx] = -x0
        prob.update(l=lo, u=hi)
        r = prob.solve()
        assert r.info.status_val in (1, 2), r.info.status

    return solve


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tinympc-python", help="python of a venv with tinympc installed")
    ap.add_argument(
        "--make-tinympc-venv", action="store_true", help="create .venv-tinympc and install tinympc"
    )
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()

    veh = default_vehicle()
    pos, vel = states_of_forward_flight(veh)
    target = (2.5, 0.0, 1.5)
    rows = {}
    ctrl = bbmpc.Controller(veh, transition=bbmpc.RateLimitedTransition(6.0, 0.04))
    ns = bbmpc._bbmpc._bench_update(ctrl, pos, vel, target, repeat=5)
    rows["bbmpc update (Rust, f64)"] = float(np.median(ns) / 1e3)
    rows["bbmpc update (Rust, f64) p99"] = float(np.percentile(ns, 99) / 1e3)
    probe = bbmpc.Controller(veh, transition=bbmpc.RateLimitedTransition(6.0, 0.04))
    moving = np.array([probe.update(p, v, target).phase != "hold" for p, v in zip(pos, vel)])
    rows["bbmpc update (Rust, f64), accelerate/brake ticks"] = float(np.median(ns[:, moving]) / 1e3)

    def py_update(p, v):
        ctrl.update(p, v, target)

    ctrl.reset()
    rows["bbmpc update (through Python)"] = median_us(py_update, list(zip(pos, vel)))
    pid = PidController(veh)
    rows["PID update (Python)"] = median_us(lambda p, v: pid.update(p, v, target), list(zip(pos, vel)))

    axis_states = np.column_stack([pos[:, 0], vel[:, 0]])[::8]
    prob = axis_problem(veh, axis_states)
    try:
        solve = osqp_solver(prob)
        rows["OSQP (same axis QP, warm)"] = median_us(solve, [(x,) for x in axis_states])
    except ImportError:
        rows["OSQP (same axis QP, warm)"] = float("nan")
    tiny_py = a.tinympc_python
    if a.make_tinympc_venv:
        venv = Path(".venv-tinympc")
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "tinympc"], check=True)
        tiny_py = str(venv / "bin" / "python")
    if tiny_py:
        script = Path(__file__).with_name("peers") / "tinympc_axis.py"
        out = subprocess.run([tiny_py, str(script)], input=json.dumps(prob), capture_output=True, text=True)
        if out.returncode == 0:
            # TinyMPC's C++ core prints a line per solve; our JSON is the last line.
            rows["TinyMPC (same axis problem)"] = json.loads(out.stdout.strip().splitlines()[-1])["median_us"]
        else:
            print(out.stderr, file=sys.stderr)
            rows["TinyMPC (same axis problem)"] = float("nan")
    try:
        from bbmpc import reference

        t = []
        for _ in range(3):
            t0 = time.perf_counter()
            reference.min_time(veh, (-2, 0, 1.5), [(2.5, 0, 1.5)], intervals=60)
            t.append(time.perf_counter() - t0)
        rows["CasADi/IPOPT minimum-time solve"] = float(np.median(t) * 1e6)
    except ImportError:
        rows["CasADi/IPOPT minimum-time solve"] = float("nan")

    base = rows["bbmpc update (Rust, f64)"]
    if a.json:
        print(json.dumps({k: {"median_us": v, "ratio": v / base} for k, v in rows.items()}, indent=1))
    else:
        print(f"{'':<50} {'median [µs]':>12} {'× bbmpc Rust':>13}")
        for k, v in rows.items():
            print(f"{k:<50} {v:>12.3f} {v / base:>13.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
