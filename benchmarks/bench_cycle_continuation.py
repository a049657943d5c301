"""Benchmark (issue 10, item 2): continuation of the minimal model's cycle
branch from Hopf point to Hopf point, steep2 and dry at the reference ζ = 1 % (issue 10
named ζ = 0.2 % for the former reference brake, see below) and dry at ζ = 0.2 % (the case of
issue 10 that did not finish; steep2 has no Hopf pair above 0.5 km/h there), and the
Hopf curve in (v, ζ), against AUTO-07p's speed.

Reference: AUTO-07p computes 470 points of the steep2 branch in 0.75 s on one
core of this machine class (issue 10): 1.6 ms per point.  Targets: both
branches finish, >= 200 points each, < 1 s each (time per point within 3× of
AUTO's, aim: equal); the Hopf curve in (v, ζ) < 0.3 s.

Prints, per case, the wall and CPU time of the best of ``--repeat`` runs (the
first run loads the compiled kernels from numba's cache and is reported
separately), the number of points, ms per point (wall), the ratio to
AUTO-07p's time per point, the work counters (Jacobian evaluations, linear
solves) and the load average: on a shared machine the wall time is inflated
by the other processes; the CPU time of this process is the quieter number
(both are judged against the targets).

    python benchmarks/bench_cycle_continuation.py [--repeat 3] [--ntst 40] [--ds-max 0.3] [--cases steep2:0.01,dry:0.01,dry:0.002:0.6]

(dry at 0.2 % spans 28.6 -> 0.7 km/h: 595 points with --ds-max 0.3, 312 with 0.6)
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

KMH = 1.0 / 3.6
AUTO_MS_PER_POINT = 750.0 / 470.0


ZETA = 0.01   # the reference damping ratio


def _timed(fn, repeat):
    out, best_w, best_c = None, np.inf, np.inf
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        best_w = min(best_w, time.perf_counter() - w)
        best_c = min(best_c, time.process_time() - c)
    return out, best_w, best_c


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ntst", type=int, default=40)
    ap.add_argument("--ds-max", type=float, default=0.3)
    ap.add_argument("--cases", default="steep2:0.01,dry:0.01,dry:0.002:0.6",
                    help="law:damping ratio[:ds_max] (dry:0.002 is issue 10's case that did not finish; its "
                         "branch spans 28.6 -> 0.7 km/h, so a larger step still gives > 300 points)")
    a = ap.parse_args(argv)
    from mtb_mbs.model.params import load_params
    from mtb_mbs.reduced import make_model
    from mtb_mbs.stability.continuation import (Collocation, ContinuationOptions,
                                                ContinuationProblem, continue_cycles,
                                                continue_equilibria)

    print(f"# load average before: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f}  (cores: {os.cpu_count()})")
    print(f"{'case':>12} {'pts':>5} {'wall_s':>7} {'cpu_s':>7} {'first_s':>7} {'ms/pt':>6} "
          f"{'x AUTO':>6} {'jac':>5} {'solves':>6}  end")
    for case in a.cases.split(","):
        fields = case.split(":")
        ch, zeta = fields[0], float(fields[1])
        ds_max = float(fields[2]) if len(fields) > 2 else a.ds_max
        # the reference damping ζ = 1 %: on the re-calibrated reference brake (pivot lever 0.337 m) the
        # minimal model has its Hopf pair there (dry 18.98/4.12, steep2 15.06/1.60 km/h); the ζ = 0.2 %
        # of issue 10 belonged to the former reference (at 0.2 % steep2's lower Hopf point is now
        # below 0.5 km/h)
        model = make_model("minimal", load_params(overrides={"friction.characteristic": ch,
                                                             "damping.modal_damping_ratio": zeta}))
        pb = ContinuationProblem.velocity(model)
        eq = continue_equilibria(pb, 30 * KMH, 0.5 * KMH,
                                 ContinuationOptions(ds=0.2, ds_max=1.0, progress=False))
        hopf = sorted(eq.of("H"), key=lambda h: -h.param)
        if len(hopf) != 2:
            print(f"{ch + f' {100 * zeta:g}%':>12} skipped: {len(hopf)} Hopf points in 30 -> 0.5 km/h, not a pair")
            continue
        h_hi, h_lo = hopf
        o = ContinuationOptions(ds=min(0.5, ds_max), ds_max=ds_max, max_steps=5000, p_min=0.1, progress=False,
                                max_wall_s=60.0)

        def run():
            return continue_cycles(pb, options=o, from_hopf=h_hi, method=Collocation(ntst=a.ntst))
        t0 = time.perf_counter()
        run()
        first = time.perf_counter() - t0
        cb, wall, cpu = _timed(run, a.repeat)
        end = cb.of("H")
        ok = cb.stop_reason.startswith("amplitude") and end and abs(end[0].param - h_lo.param) < 0.05 * KMH
        ms = 1e3 * wall / len(cb)
        print(f"{ch + f' {100 * zeta:g}%':>12} {len(cb):5d} {wall:7.3f} {cpu:7.3f} {first:7.3f} {ms:6.2f} "
              f"{ms / AUTO_MS_PER_POINT:6.2f} {cb.stats['rhs_jacobian_calls']:5d} "
              f"{cb.stats['linear_solves']:6d}  "
              + (f"H {end[0].param / KMH:.4f} km/h (sweep {h_lo.param / KMH:.4f})" if ok
                 else f"NOT FINISHED: {cb.stop_reason}"))
        yn = lambda ok: "met" if ok else "NOT met"  # noqa: E731
        print(f"{'':>12} targets (wall / cpu): >= 200 points {yn(len(cb) >= 200)}; < 1 s "
              f"{yn(wall < 1.0)} / {yn(cpu < 1.0)}; within 3x of AUTO per point "
              f"{yn(ms < 3 * AUTO_MS_PER_POINT)} / {yn(1e3 * cpu / len(cb) < 3 * AUTO_MS_PER_POINT)}")

    # Hopf curve in (v, ζ): minimal model, steep2, from the reference ζ = 1 % (the Jacobians of the
    # quarter models are exact).  Model factory: with the frame mode built once (the
    # undamped frame mode does not depend on ζ; only d_T = 2 ζ I_P ω_f does) and the
    # plain factory, which recomputes the frame modes for every ζ.
    from mtb_mbs.reduced.common import frame_mode_data
    from mtb_mbs.stability.two_parameter import continue_hopf_curve
    base = load_params(overrides={"friction.characteristic": "steep2"})
    mode = frame_mode_data(base)
    for label, factory, rep in (("mode reused", lambda P: make_model("minimal", P, mode=mode), a.repeat),
                                ("plain", lambda P: make_model("minimal", P), 1)):
        def curve():
            return continue_hopf_curve(factory, "damping.modal_damping_ratio", ZETA, 15.0,
                                       ContinuationOptions(ds=0.05, ds_max=0.3, p_min=0.0015,
                                                           p_max=0.05, progress=False),
                                       params=base, v_max_kmh=60.0)
        t0 = time.perf_counter()
        c = curve()
        first = time.perf_counter() - t0
        c, wall, cpu = _timed(curve, rep)
        f = c.maximum_parameter()
        print(f"{'Hopf (v, ζ)':>12} {len(c):5d} {wall:7.3f} {cpu:7.3f} {first:7.3f} "
              f"{1e3 * wall / len(c):6.2f}   factory {label}: fold ζ = {f.param:.5f} at "
              f"{f.v_kmh:.2f} km/h; target < 0.3 s (wall / cpu) {'met' if wall < 0.3 else 'NOT met'}"
              f" / {'met' if cpu < 0.3 else 'NOT met'}")
    print(f"# load average after: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f}")


if __name__ == "__main__":
    main()
