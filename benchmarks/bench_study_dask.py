"""Benchmark: a Monte Carlo study (friction scatter, frame model by default) on
dask.distributed local clusters of 1 and 2 workers: variants per second,
parallel efficiency at 2 workers (target >= 80 %) and the scheduler overhead
per task, the numbers docs/architecture.md uses to estimate the scaling to
many machines.

    python benchmarks/bench_study_dask.py [--model frame] [--n 120] [--velocities 60] [--json]

Measured (each on a fresh results directory, the clusters started and warmed
up before the clock runs, so worker start-up and JIT loading are reported
apart):

* serial: ``run_study(jobs=1)`` in this process (no dask), the baseline;
* dask k = 1, 2: ``run_study(scheduler=...)`` on a LocalCluster of k
  single-threaded worker processes; rate_k = variants / wall;
  efficiency = rate_2 / (2 rate_1);
* overhead per task = (k · wall − Σ task compute time) / variants, the compute
  time measured inside the tasks (timing.json): what one task costs besides
  its own work (submission, scheduling, transfer of the variant and the
  result, the client's atomic write) — from the 1-worker run, where it is not
  hidden by the other worker;
* round trip of an empty task through the same engine (1 worker): the
  scheduler's floor;
* to tell the engine's loss from CPU contention: the workers' busy fraction
  (Σ task time / (k · wall)) and the slowdown of one task at 2 workers against
  1 worker (1.0 when two cores are free; > 1 when other processes share them).

The machine is shared: the load average (``uptime``) before and after is
printed with the numbers; numbers under load are noisy (efficiency suffers
most when the other engineers' processes take the second core).
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

STUDY = """
[study]
name = "bench_dask"
model = "{model}"
velocities_kmh = {{from = 60.0, to = 0.5, n = {nv}}}
[params]
friction.characteristic = "custom"
friction.custom = {{law = "stribeck", mu_s = 0.2, mu_k = 0.09, v_s_kmh = 15.0, exponent = 2.0}}
[sample]
n = {n}
seed = 2026
[sample.dist]
friction.custom.mu_k = {{dist = "lognormal", median = 0.09, cv = 0.3, low = 0.03, high = 0.2}}
friction.custom.v_s_kmh = {{dist = "lognormal", median = 15.0, cv = 0.3, low = 3.0}}
damping.modal_damping_ratio = {{dist = "uniform", low = 0.005, high = 0.015}}
"""


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "uptime not available"


def _noop(shared, item):
    return item


def _warm(study, variant):
    """Import and JIT-load the model code on a worker (not timed)."""
    from mtb_mbs.studies import runner

    runner._compute_variant(study, variant)
    return os.getpid()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="frame", choices=("minimal", "frame", "corner", "full"))
    ap.add_argument("--n", type=int, default=120, help="samples (variants)")
    ap.add_argument("--velocities", type=int, default=60, help="velocities per sweep")
    ap.add_argument("--noop", type=int, default=400, help="empty tasks for the round-trip floor")
    ap.add_argument("--json", action="store_true", help="print the numbers as JSON too")
    args = ap.parse_args(argv)

    from distributed import Client, LocalCluster

    from mtb_mbs import studies as S
    from mtb_mbs.studies.engine import Engine, run_tasks

    load_before = uptime()
    tmp = Path(tempfile.mkdtemp(prefix="bench_dask_"))
    path = tmp / "bench.toml"
    path.write_text(textwrap.dedent(STUDY.format(model=args.model, nv=args.velocities, n=args.n)))
    st = S.load_study(path)
    n = len(st.variants)
    out: dict = {"model": args.model, "variants": n, "velocities": args.velocities,
                 "cores": S.local_cores(), "load_before": load_before}

    def timed(label, **kw):
        d = tmp / label
        t0 = time.perf_counter()
        S.run_study(st, d, progress=False, plots=False, **kw)
        wall = time.perf_counter() - t0
        tj = json.loads((d / "timing.json").read_text())
        compute = sum(v.get("wall_s", 0.0) for v in tj["variants"].values())
        return wall, compute

    # serial baseline (warm this process first)
    _warm(st, st.variants[0])
    wall, compute = timed("serial", jobs=1)
    out["serial"] = {"wall_s": wall, "rate_per_s": n / wall, "task_compute_s": compute / n}
    print(f"serial (this process): {n} variants in {wall:.2f} s = {n / wall:.2f} variants/s "
          f"(task {1e3 * compute / n:.1f} ms)")

    for k in (1, 2):
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=k, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
        client = Client(cluster, set_as_default=False)
        t_start = time.perf_counter() - t0
        t0 = time.perf_counter()
        client.run(_warm, st, st.variants[0])
        t_warm = time.perf_counter() - t0
        try:
            if k == 1:
                t0 = time.perf_counter()
                run_tasks(_noop, None, list(range(args.noop)), [f"noop-{i}-{time.time_ns()}" for i in range(args.noop)],
                          lambda it, r: None, lambda it, m: None,
                          engine=Engine(scheduler=cluster.scheduler_address), prefix="bench")
                rt = (time.perf_counter() - t0) / args.noop
                out["noop_round_trip_ms"] = 1e3 * rt
                print(f"empty task round trip (1 worker, {args.noop} tasks): {1e3 * rt:.2f} ms per task")
            wall, compute = timed(f"dask{k}", scheduler=cluster.scheduler_address)
        finally:
            client.close()
            cluster.close()
        over = (k * wall - compute) / n
        busy = compute / (k * wall)
        out[f"dask{k}"] = {"wall_s": wall, "rate_per_s": n / wall, "task_compute_s": compute / n,
                           "overhead_per_task_ms": 1e3 * over, "busy_fraction": busy,
                           "cluster_start_s": t_start,
                           "worker_warmup_s": t_warm}
        print(f"dask, {k} worker{'s' if k > 1 else ''}: {n} variants in {wall:.2f} s = {n / wall:.2f} variants/s "
              f"(task {1e3 * compute / n:.1f} ms, overhead {1e3 * over:.2f} ms/task, workers busy {100 * busy:.0f} %; "
              f"cluster start {t_start:.1f} s, "
              f"worker warm-up {t_warm:.1f} s)")
    eff = out["dask2"]["rate_per_s"] / (2 * out["dask1"]["rate_per_s"])
    out["efficiency_2_workers"] = eff
    out["speedup_2_vs_serial"] = out["dask2"]["rate_per_s"] / out["serial"]["rate_per_s"]
    out["load_after"] = uptime()
    slow = out["dask2"]["task_compute_s"] / out["dask1"]["task_compute_s"]
    out["task_slowdown_2_vs_1"] = slow
    print(f"efficiency at 2 workers: {100 * eff:.0f} % (target >= 80 %: {'OK' if eff >= 0.8 else 'MISSED'}); "
          f"2 workers vs serial: x{out['speedup_2_vs_serial']:.2f}")
    print(f"  of which the engine: workers busy {100 * out['dask2']['busy_fraction']:.0f} % of the wall time at 2 "
          f"workers; CPU contention: a task took x{slow:.2f} as long with 2 workers as with 1 "
          f"(x1.00 on an idle machine with 2 free cores)")
    print(f"load before: {load_before}")
    print(f"load after:  {out['load_after']}")
    if args.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
