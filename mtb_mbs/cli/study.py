"""`mtb-mbs study STUDY.toml [-o DIR] [--json] [--force] [-j N]`: design-variant study
(linear stability of every variant over velocity, optional time simulation),
resumable; prints one row per variant (see mtb_mbs.studies).
"""
from __future__ import annotations

import json
from pathlib import Path


def register(subparsers) -> None:
    s = subparsers.add_parser("study", help="design-variant study: stability of parameter variants "
                              "over velocity (beam stiffness, segmentation, friction, eddy currents)")
    s.add_argument("study_file", metavar="STUDY.toml", help="study file (e.g. studies/beam_stiffness.toml)")
    s.add_argument("-o", "--output", metavar="DIR", help="results directory (default: out/study_<name>)")
    s.add_argument("--json", action="store_true", help="print summary.json instead of the table")
    s.add_argument("--force", action="store_true", help="recompute every variant (ignore finished files)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("-j", "--jobs", type=int, default=1, metavar="N",
                   help="compute variants in N worker processes (default 1)")
    s.set_defaults(func=cmd_study)


def _f(x, fmt) -> str:
    return "-" if x is None else format(x, fmt)


def table(res) -> str:
    st = res.study
    lines = [f"# study {st.name}: {st.model} model, {len(st.variants)} variants, "
             f"{max(st.velocities_kmh):g} -> {min(st.velocities_kmh):g} km/h ({len(st.velocities_kmh)} velocities); "
             f"computed {len(res.computed)}, loaded {len(res.loaded)}, {res.wall_s:.1f} s"]
    sim = st.any_simulation
    w = max([len(r["name"]) for r in res.rows] + [7])
    head = (f"{'variant':<{w}} {'mode_Hz':>8} {'maxRe_1/s':>10} {'at_kmh':>7} {'f_Hz':>6}  "
            f"{'Hopf km/h (Hz)':<28} {'unstable km/h':<20} {'frame-pair Hopf':<15}")
    if sim:
        head += f" {'sim_f_Hz':>8} {'yaw_mrad':>9} {'grows':>5}"
    lines.append(head)
    for r in res.rows:
        hopf = ", ".join(f"{v:.1f} ({f:.1f})" for v, f in zip(r["hopf_v_kmh"], r["hopf_freq_hz"])) or "none"
        unst = ", ".join(f"{a:.1f}-{b:.1f}" for a, b in r["unstable_ranges_kmh"]) or "none"
        if r["status"] != "ok":
            hopf, unst = "error", r.get("error", "")[:60]
        line = (f"{r['name']:<{w}} {_f(r['frame_mode_hz'], '8.2f')} {_f(r['max_real_per_s'], '10.3f')} "
                f"{_f(r['v_at_max_real_kmh'], '7.1f')} {_f(r['freq_at_max_real_hz'], '6.1f')}  {hopf:<28} {unst:<20} "
                f"{', '.join(f'{x:.1f}' for x in r.get('frame_pair_hopf_v_kmh', [])) or 'none':<15}")
        if sim:
            amp = r.get("sim_max_yaw_amplitude_rad")
            line += (f" {_f(r.get('sim_dominant_frequency_hz'), '8.2f')} "
                     f"{_f(None if amp is None else 1e3 * amp, '9.4f')} {str(r.get('sim_vibrations_grow')):>5}")
        lines.append(line)
    lines.append("# Hopf: critical pair (largest Re); frame-pair Hopf: the pair nearest the frame mode frequency")
    lines.append(f"# wrote {res.out_dir}/summary.csv, summary.json, "
                 + ", ".join(Path(f).name for f in res.files if str(f).endswith(".png")))
    return "\n".join(lines)


def cmd_study(args) -> int:
    from mtb_mbs.studies import load_study, run_study

    from mtb_mbs.model.params import ParameterError

    if args.jobs < 1:
        raise ParameterError(f"--jobs {args.jobs}: must be >= 1")
    import sys

    st = load_study(args.study_file)   # validates every variant before anything runs
    for note in st.notes:
        print(f"mtb-mbs study: note: {note}", file=sys.stderr)
    out = Path(args.output) if args.output else Path("out") / f"study_{st.name}"
    res = run_study(st, out, progress=not (args.no_progress or args.json), force=args.force,
                    jobs=args.jobs)
    if args.json:
        print((out / "summary.json").read_text())
    else:
        print(table(res))
    return 0
