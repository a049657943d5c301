"""Wall time of `mtb-mbs stability --model full` (issue 9: < 1 min for 40 velocities on one core).

    OMP_NUM_THREADS=1 python benchmarks/bench_full_stability.py [--n 40] [--friction dry,contaminated]

Runs the whole analysis of the CLI (quasi-steady states, exact Jacobians, eigenvalues, Hopf points
refined to 0.01 km/h with their modes by shape, energy split of the corner-yaw mode at every
velocity) in-process after one warm-up (numba compilation excluded, reported separately), and
prints the time per friction characteristic, per velocity and the Hopf points found.
"""
from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--friction", default="dry,contaminated")
    a = ap.parse_args()
    from mtb_mbs.cli.stability import analyse
    from mtb_mbs.model.params import load_params

    t0 = time.perf_counter()
    analyse("full", load_params(), n=4)
    print(f"warm-up (compilation, caches): {time.perf_counter() - t0:.2f} s; load {os.getloadavg()[0]:.2f}")
    for name in a.friction.split(","):
        p = load_params(overrides={"friction.characteristic": name})
        t0 = time.perf_counter()
        r = analyse("full", p, n=a.n)
        dt = time.perf_counter() - t0
        hopf = ", ".join(f"{h['v_kmh']:.2f} km/h {h['mode']}" for h in r["hopf"]) or "none"
        print(f"{name:14s} {a.n} velocities: {dt:6.2f} s ({1e3 * dt / a.n:.1f} ms per velocity, target < 60 s); "
              f"Hopf: {hopf}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
