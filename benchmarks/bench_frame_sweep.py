"""Benchmark: 300-point velocity sweep (150 -> 0.5 km/h) of the brake frame
model: quasi-steady state (continuation, chord Newton), central-difference
Jacobian (all 24 perturbed states in one vectorized model.core call) and
eigenvalues at every velocity.  Target: < 2 s on one core.

    python benchmarks/bench_frame_sweep.py [--n 300] [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    from mtb_mbs.reduced import BrakeFrameModel
    from mtb_mbs.stability import find_hopf_points, velocity_grid_kmh, velocity_sweep
    from mtb_mbs.stability.hopf import KMH

    t0 = time.perf_counter()
    model = BrakeFrameModel()
    t_build = time.perf_counter() - t0
    v = velocity_grid_kmh(150.0, 0.5, args.n) * KMH
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        sw = velocity_sweep(model, v)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    hopf = find_hopf_points(model, sw)
    t_hopf = time.perf_counter() - t0
    best = min(times)
    print(f"brake frame model: build {t_build:.3f} s; {args.n}-point sweep "
          f"best {best:.3f} s of {args.repeat} (all: {', '.join(f'{t:.3f}' for t in times)}); "
          f"Hopf search {t_hopf:.3f} s ({len(hopf)} points); max Re λ = {sw.max_real.max():.4f} 1/s")
    print(f"target < 2 s: {'OK' if best < 2.0 else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
