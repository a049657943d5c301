"""Speed of the full model (issue 13): real-time factors, µs per right-hand side, the full-model
stability sweep and peak memory, the new configuration against the previous one IN THE SAME RUN.

    python benchmarks/bench_speed.py [--duration S] [--scenarios a,b] [--ne 5,9] [--sweep-n 40]

Every measurement runs in a fresh single-threaded subprocess pinned to one core (taskset -c 0,
OMP/BLAS threads 1); each child first integrates 0.05 s untimed (numba compilation, caches),
then the timed run. Configurations:

  baseline  the scenario as shipped: Exudyn DOPRI5 on the assembled model (default, exact)
  RODAS4    solver.method = "RODAS4", rtol 1e-6, atol 1e-9, max_step_s 1e-2: the compiled
            Rosenbrock integrator on FullModel with the exact Jacobian (issue 13 item 1;
            accuracy against the baseline in tests/test_rodas4.py)

Printed: RTF = simulated time / wall time of the integration (RTF tot incl. set-up and
post-processing), solver steps, RHS evaluations, µs per RHS evaluation (integration wall /
evaluations: the whole per-stage cost incl. the integrator), peak resident memory; the ratio
RODAS4/baseline; µs of single calls (compiled RHS, compiled Jacobian, Python FullModel.rhs,
the Exudyn assembled RHS); the sweep of the full model over n velocities 150 -> 0.5 km/h with
Hopf refinement (exact Jacobian; baseline: central differences of the assembled Exudyn RHS);
the RTF of frame = "beams" on a short critical braking run; and `uptime` (numbers under load
are noisy: compare ratios).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
FAST = {"method": "RODAS4", "rtol": 1e-6, "atol": 1e-9, "max_step_s": 1e-2}

RUN_CHILD = r"""
import dataclasses, json, resource, sys, time
sys.path.insert(0, {root!r})
from mtb_mbs.model.scenario import load_scenario
from mtb_mbs.model.params import load_params
from mtb_mbs.mbs.simulate import run
name, n_e, duration, solver = {name!r}, {n_e!r}, {duration!r}, {solver!r}
sc = load_scenario(name)
params = load_params(sc.path, section="params", overrides={{"elements.n_e": n_e}})
man = sc.manoeuvre if duration is None else dataclasses.replace(sc.manoeuvre, duration_s=min(duration, sc.manoeuvre.duration_s))
sol = sc.solver if solver is None else dataclasses.replace(sc.solver, **solver)
sc = dataclasses.replace(sc, params=params, manoeuvre=man, solver=sol)
warm = dataclasses.replace(sc, manoeuvre=dataclasses.replace(man, duration_s=0.05))
run(warm, progress=False)
t0 = time.perf_counter()
res = run(sc, progress=False)
wall = time.perf_counter() - t0
T = float(res.t[-1])
print(json.dumps(dict(sim_s=T, solve_s=res.wall_solve_s, total_s=wall, rtf=res.real_time_factor, rtf_total=T / wall,
                      steps=res.n_steps, evals=res.n_eval, us_per_rhs=1e6 * res.wall_solve_s / max(res.n_eval, 1),
                      peak_MB=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))
"""

CALLS_CHILD = r"""
import json, sys, time
sys.path.insert(0, {root!r})
import numpy as np, numba
from mtb_mbs.model.scenario import load_scenario
from mtb_mbs.model.params import load_params
from mtb_mbs.mbs.assembly import Drive, build_model
from mtb_mbs.mbs.full_rhs import FullModel, full_fun, full_jac
from mtb_mbs.mbs.linearize import AssembledRHS, constant_inputs
sc = load_scenario("reference_braking")
p = load_params(sc.path, section="params", overrides={{"elements.n_e": {n_e!r}}})
v, u = 20.0, float(p.supply.u_B_V)
m = build_model(p, Drive(v0_m_s=v, u_on_V=u))
fm = FullModel.from_model(m)
x = fm.steady_state(v, u)
x[12:24] += 1e-3
args = fm.kernel_args(v, -1.5, u)
out, J, ft = np.empty(28), np.empty((28, 28)), np.empty(28)

@numba.njit
def loop_f(x, args, out, n):
    for i in range(n):
        full_fun(0.1, x, args, out)

@numba.njit
def loop_j(x, args, J, ft, n):
    for i in range(n):
        full_jac(0.1, x, args, J, ft)

def timed(f, n):
    f(10)
    t0 = time.perf_counter(); f(n); return 1e6 * (time.perf_counter() - t0) / n

def py(fn):
    def g(n):
        for i in range(n):
            fn()
    return g

with constant_inputs(m, v, u):
    asm = AssembledRHS(m)
    r = dict(compiled_rhs_us=timed(lambda n: loop_f(x, args, out, n), 20000),
             compiled_jacobian_us=timed(lambda n: loop_j(x, args, J, ft, n), 5000),
             python_fullmodel_rhs_us=timed(py(lambda: fm.rhs(x, v, u)), 5000),
             python_fullmodel_jacobian_us=timed(py(lambda: fm.jacobian(x, v, u)), 2000),
             exudyn_assembled_rhs_us=timed(py(lambda: asm(0.0, x)), 2000))
print(json.dumps(r))
"""

SWEEP_CHILD = r"""
import json, sys, time
sys.path.insert(0, {root!r})
import numpy as np
from mtb_mbs.model.scenario import load_scenario
from mtb_mbs.mbs.assembly import Drive, build_model
from mtb_mbs.mbs.full_rhs import FullModel
from mtb_mbs.mbs.full_system import FullSystem
from mtb_mbs.mbs import linearize as lin
from mtb_mbs.stability import find_hopf_points, velocity_grid_kmh, velocity_sweep
sc = load_scenario({name!r})
p = sc.params
u = float(p.supply.u_B_V)
v = velocity_grid_kmh(150.0, 0.5, {n!r}) / 3.6
system = FullSystem.from_model(FullModel(p), u)
velocity_sweep(system, v[:3])                       # warm-up (compilation)
t0 = time.perf_counter()
sw = velocity_sweep(system, v)
t1 = time.perf_counter()
hopf = find_hopf_points(system, sw)
t2 = time.perf_counter()
# baseline Jacobian: central differences of the assembled Exudyn RHS (the former linearize.jacobian)
m = build_model(p, Drive(v0_m_s=v[0], u_on_V=u))
t3 = time.perf_counter()
ev_fd = []
for vv, x0 in zip(v, sw.x0):
    A = lin.jacobian(m, x0, vv, u, method="fd")
    ev_fd.append(np.linalg.eigvals(A))
t4 = time.perf_counter()
err = max(np.min(np.abs(e_fd[:, None] - e[None, :]), axis=1).max() / np.abs(e).max() for e_fd, e in zip(ev_fd, sw.eigvals))
print(json.dumps(dict(n=len(v), sweep_s=t1 - t0, hopf_s=t2 - t1, hopf=[h.as_dict() for h in hopf],
                      fd_jacobians_s=t4 - t3, fd_vs_exact_eig_rel=float(err))))
"""


def _child(code: str) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", MPLBACKEND="Agg")
    cmd = [sys.executable, "-c", code]
    if sys.platform.startswith("linux"):
        cmd = ["taskset", "-c", "0"] + cmd
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        lines = out.stderr.strip().splitlines()
        raise RuntimeError(lines[-1] if lines else f"exit code {out.returncode}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "uptime not available"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="cap the simulated duration (s); default: full scenario")
    ap.add_argument("--scenarios", default="reference_braking,critical_braking")
    ap.add_argument("--ne", default="5,9")
    ap.add_argument("--sweep-n", type=int, default=40)
    ap.add_argument("--beams-duration", type=float, default=1.0, help="simulated time of the beams run (s)")
    a = ap.parse_args(argv)
    print(f"machine load before: {_uptime()}")
    print(f"{'scenario':18s} {'n_e':>3s} {'config':>8s} {'sim s':>6s} {'solve s':>8s} {'RTF':>7s} {'RTF tot':>7s} "
          f"{'steps':>7s} {'RHS':>8s} {'us/RHS':>7s} {'peak MB':>8s} {'RTF ratio':>9s}")
    rtf = {}
    for name in a.scenarios.split(","):
        for n_e in (int(x) for x in a.ne.split(",")):
            base = None
            for label, solver in (("baseline", None), ("RODAS4", FAST)):
                try:
                    r = _child(RUN_CHILD.format(root=ROOT, name=name, n_e=n_e, duration=a.duration, solver=solver))
                except RuntimeError as exc:
                    print(f"{name:18s} {n_e:3d} {label:>8s} FAILED: {exc}")
                    continue
                base = r if label == "baseline" else base
                ratio = r["rtf"] / base["rtf"] if base else float("nan")
                rtf[(name, n_e, label)] = r["rtf"]
                print(f"{name:18s} {n_e:3d} {label:>8s} {r['sim_s']:6.2f} {r['solve_s']:8.3f} {r['rtf']:7.1f} "
                      f"{r['rtf_total']:7.1f} {r['steps']:7d} {r['evals']:8d} {r['us_per_rhs']:7.2f} {r['peak_MB']:8.0f} "
                      f"{ratio:9.2f}", flush=True)
    for name in a.scenarios.split(","):
        for label in ("baseline", "RODAS4"):
            k5, k9 = (name, 5, label), (name, 9, label)
            if k5 in rtf and k9 in rtf:
                print(f"{name} {label}: RTF(n_e=5)/RTF(n_e=9) = {rtf[k5] / rtf[k9]:.2f} (target <= 1.5)")
    print("\nsingle calls (µs per call, one core):")
    for n_e in (int(x) for x in a.ne.split(",")):
        try:
            c = _child(CALLS_CHILD.format(root=ROOT, n_e=n_e))
        except RuntimeError as exc:
            print(f"  n_e = {n_e}: FAILED: {exc}")
            continue
        print(f"  n_e = {n_e}: " + ", ".join(f"{k} {v:.2f}" for k, v in c.items()))
    print(f"\nfull-model stability sweep ({a.sweep_n} velocities 150 -> 0.5 km/h, exact Jacobian, Hopf refined):")
    for name in a.scenarios.split(","):
        try:
            s = _child(SWEEP_CHILD.format(root=ROOT, name=name, n=a.sweep_n))
        except RuntimeError as exc:
            print(f"  {name}: FAILED: {exc}")
            continue
        hp = ", ".join(f"{h['v_kmh']:.2f} km/h {h['freq_hz']:.1f} Hz ({h['kind']})" for h in s["hopf"]) or "none"
        print(f"  {name}: sweep {s['sweep_s']:.3f} s + Hopf {s['hopf_s']:.3f} s (target < 5 s); Hopf points: {hp}; "
              f"baseline (assembled-RHS central differences, Jacobians only) {s['fd_jacobians_s']:.3f} s = "
              f"{s['fd_jacobians_s'] / max(s['sweep_s'], 1e-9):.1f}x the exact sweep; its eigenvalue error "
              f"{s['fd_vs_exact_eig_rel']:.1e} (relative to max |λ|)")
    print("\nframe = \"beams\" (Exudyn beam elements, GeneralizedAlpha h = 1 ms, sparse solver, exact user-force "
          "Jacobian; target RTF >= 0.1):")
    try:
        r = _child(RUN_CHILD.format(root=ROOT, name="critical_braking", n_e=5, duration=a.beams_duration,
                                    solver={"method": "GeneralizedAlpha", "max_step_s": 1e-3}).replace(
            "sc = dataclasses.replace(sc, params=params, manoeuvre=man, solver=sol)",
            "sc = dataclasses.replace(sc, params=params, manoeuvre=man, solver=sol, "
            "model=dataclasses.replace(sc.model, frame='beams'))"))
        print(f"  critical_braking n_e = 5, {r['sim_s']:.2f} s: RTF {r['rtf']:.2f} (RTF tot {r['rtf_total']:.2f}), "
              f"steps {r['steps']}, peak {r['peak_MB']:.0f} MB")
    except RuntimeError as exc:
        print(f"  FAILED: {exc}")
    print(f"\nmachine load after: {_uptime()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
