"""Real-time factor (simulated s per wall s, one core) of the Exudyn frame model.

    python benchmarks/bench_exudyn_rtf.py [--duration S] [--scenarios a,b] [--ne 5,9] [--method DOPRI5]

Runs reference_braking and constant_velocity for n_e = 5 and 9, each in a fresh
single-threaded subprocess, and prints the real-time factor of the time
integration (RTF = simulated time / wall time of SolveDynamic), the RTF of
the whole run incl. set-up and post-processing, the solver steps, the core
evaluations per simulated second, and the peak resident memory of the process.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

CHILD = r"""
import dataclasses, json, resource, sys, time
sys.path.insert(0, {root!r})
from mtb_mbs.model.scenario import load_scenario
from mtb_mbs.model.params import load_params
from mtb_mbs.mbs.simulate import run
name, n_e, duration, method = {name!r}, {n_e!r}, {duration!r}, {method!r}
sc = load_scenario(name)
params = load_params(sc.path, section="params", overrides={{"elements.n_e": n_e}})
man = sc.manoeuvre if duration is None else dataclasses.replace(sc.manoeuvre, duration_s=min(duration, sc.manoeuvre.duration_s))
sol = sc.solver if method is None else dataclasses.replace(sc.solver, method=method)
sc = dataclasses.replace(sc, params=params, manoeuvre=man, solver=sol)
t0 = time.perf_counter()
res = run(sc, progress=False)
wall = time.perf_counter() - t0
T = float(res.t[-1])
print(json.dumps(dict(scenario=name, n_e=n_e, method=sc.solver.method, sim_s=T, solve_s=res.wall_solve_s, total_s=wall,
                      rtf=res.real_time_factor, rtf_total=T / wall, steps=res.n_steps,
                      evals_per_sim_s=res.n_eval / T, peak_rss_MB=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="cap the simulated duration (s); default: full scenario")
    ap.add_argument("--scenarios", default="reference_braking,constant_velocity")
    ap.add_argument("--ne", default="5,9")
    ap.add_argument("--method", default=None, help="override the scenario's solver method")
    a = ap.parse_args(argv)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    rows = []
    print(f"{'scenario':20s} {'n_e':>3s} {'method':>8s} {'sim s':>7s} {'solve s':>8s} {'RTF':>6s} {'RTF tot':>7s} "
          f"{'steps':>7s} {'eval/s':>8s} {'peak MB':>8s}")
    for name in a.scenarios.split(","):
        for n_e in (int(x) for x in a.ne.split(",")):
            code = CHILD.format(root=ROOT, name=name, n_e=n_e, duration=a.duration, method=a.method)
            cmd = [sys.executable, "-c", code]
            if sys.platform.startswith("linux"):
                cmd = ["taskset", "-c", "0"] + cmd
            out = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if out.returncode != 0:
                print(f"{name:20s} {n_e:3d} FAILED: {out.stderr.strip().splitlines()[-1]}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(r)
            print(f"{name:20s} {n_e:3d} {r['method']:>8s} {r['sim_s']:7.2f} {r['solve_s']:8.2f} {r['rtf']:6.2f} "
                  f"{r['rtf_total']:7.2f} {r['steps']:7d} {r['evals_per_sim_s']:8.0f} {r['peak_rss_MB']:8.0f}")
    return rows


if __name__ == "__main__":
    main()
