"""Headless 3D vibration animation (self-contained meshcat HTML) and contact sheets of a run.

Input is a results directory of `mtb-mbs run` (docs/architecture.md, "Results
directory"): `timeseries.npz` (t, q (nt,4,3), F_N (nt,4,n_e), v_rel
(nt,4,n_e,2), F_brake, ...) and `params.json` (loaded with
`mtb_mbs.model.params.params_from_dict`).

Scene (vehicle frame, x forward, y left, z up; MODEL §1): static rails, the
four rigid corner magnets with their brake elements (meshes from
`geometry.meshes`, body coordinates), and the four beams. The corner motion
q_k = (x_k, y_k, psi_k) is amplified about a reference q_ref (the window mean
for amplify="vibration", zero for "displacement"), qa = q_ref + scale (q − q_ref),
and applied with exact rigid kinematics, r_world = X_k + (qa_x, qa_y) + R(qa_psi) r_body. The
beams are clamped to the magnets (geometry.layout); their deformed centre line
between the attachment points A (s = 0) and B (s = 1) is interpolated from the
end displacements with the beam shape functions: linear for the axial
displacement u(s), cubic Hermite for the lateral deflection,
    w(s) = H1 w_A + H2 L theta_A + H3 w_B + H4 L theta_B,
    H1 = 1 - 3s^2 + 2s^3, H2 = s - 2s^2 + s^3, H3 = 3s^2 - 2s^3, H4 = s^3 - s^2,
with theta = the yaw of the magnet the end is clamped to. Each beam is drawn as
`n_seg` rigid segments along the chords of that curve, so the HTML stores only
per-body transforms per frame (plus one colour track per brake element).

Element colour: normal force F_N (colour map over [0, max F_N in the window])
or stick/slip (stick when |v_rel| < 2 eps_v, MODEL §4).

The viewer (meshcat's bundled `main.min.js`) and all commands are inlined; the
file needs no network. URL fragment `#t=<simulation time s>` or `#frame=<n>`
pauses the animation at that instant (used for reproducible screenshots).
"""
from __future__ import annotations

import base64
import json
import math
import os
import re
import shutil
import subprocess
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "AnimationInputError", "Results", "AnimationData", "load_results", "default_scale",
    "beam_specs", "beam_centerline", "corner_world_poses", "amplified", "build_animation", "export_animation",
    "read_animation_html", "dominant_frequency", "operating_deflection_shape", "contact_sheet",
    "screenshot_html", "find_chromium", "COLOR_MODES", "AMPLIFY_MODES",
]

COLOR_MODES = ("normal_force", "stick_slip")
AMPLIFY_MODES = ("vibration", "displacement")
REQUIRED_KEYS = ("t", "q")
FPS_RANGE = (1, 240)
N_SEG_DEFAULT = 8
DEFAULT_PEAK_FRACTION = 0.05   # peak amplified corner displacement / magnet length
MIN_VISIBLE_AMPLITUDE_M = 1e-6  # default scale never amplifies less than this to the 5 % peak
META_ID = "mtb-animation-meta"
_ROOT = "/meshcat/mtb"


class AnimationInputError(ValueError):
    """Bad input to the animation export (results directory, time window, scale, fps, colour mode)."""


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Results:
    """The parts of a results directory the animation needs."""

    path: Path
    t: np.ndarray                 # (nt,)
    q: np.ndarray                 # (nt, 4, 3)
    F_N: np.ndarray | None        # (nt, 4, n_e)
    v_rel: np.ndarray | None      # (nt, 4, n_e, 2)
    F_brake: np.ndarray | None    # (nt,)
    frame: object                 # geometry.layout.FrameLayout
    elements: object              # geometry.layout.ElementLayout
    eps_v_m_per_s: float | None
    params_source: str            # "params.json" or "defaults"


def _layout_defaults():
    """(frame, elements, eps_v) from mtb_mbs.model.params defaults, else geometry.layout defaults."""
    try:
        from mtb_mbs.model.params import load_params
        p = load_params()
        return p.frame, p.elements, float(p.friction.eps_v_m_per_s)
    except ImportError:
        from geometry.layout import ElementLayout, FrameLayout
        return FrameLayout(), ElementLayout(), None


def load_results(results_dir) -> Results:
    """Read timeseries.npz and params.json of a results directory; AnimationInputError if absent/foreign."""
    if results_dir is None:
        raise AnimationInputError("results_dir: a results directory of `mtb-mbs run` is required")
    path = Path(results_dir)
    if not path.exists():
        raise AnimationInputError(f"results_dir '{path}': does not exist")
    if not path.is_dir():
        raise AnimationInputError(f"results_dir '{path}': is not a directory")
    ts = path / "timeseries.npz"
    if not ts.is_file():
        raise AnimationInputError(f"results_dir '{path}': no timeseries.npz, not a results directory of `mtb-mbs run`")
    try:
        with np.load(ts, allow_pickle=False) as z:
            data = {k: np.asarray(z[k]) for k in z.files}
    except Exception as exc:  # corrupt / not an npz
        raise AnimationInputError(f"'{ts}': cannot be read as .npz ({exc})") from None
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise AnimationInputError(f"'{ts}': missing key(s) {missing}; a results timeseries needs {list(REQUIRED_KEYS)}")
    t = np.asarray(data["t"], dtype=float).reshape(-1)
    nt = t.size
    q = np.asarray(data["q"], dtype=float)
    if q.shape == (nt, 12):
        q = q.reshape(nt, 4, 3)
    if q.shape != (nt, 4, 3):
        raise AnimationInputError(f"'{ts}': key 'q' has shape {q.shape}, expected (nt, 4, 3) with nt = {nt}")
    if nt < 2:
        raise AnimationInputError(f"'{ts}': key 't' has {nt} sample(s), need at least 2")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0)):
        raise AnimationInputError(f"'{ts}': key 't' must be finite and non-decreasing")
    keep = np.ones(nt, dtype=bool)
    keep[:-1] = np.diff(t) > 0              # repeated output times: keep the last sample
    bad = ~np.all(np.isfinite(q.reshape(nt, -1)), axis=1)
    if bad.any():                           # e.g. a diverged run: animate up to the first non-finite sample
        first = int(np.argmax(bad))
        warnings.warn(f"'{ts}': q is non-finite from t = {t[first]:g} s on; animating up to there", stacklevel=2)
        keep[first:] = False
    if not keep.all():
        data = {k: (np.asarray(v)[keep] if np.ndim(v) and np.shape(v)[0] == nt else v) for k, v in data.items()}
        t, q = np.asarray(data["t"], dtype=float).reshape(-1), q[keep]
        nt = t.size
        if nt < 2:
            raise AnimationInputError(f"'{ts}': fewer than 2 distinct finite samples")

    pj = path / "params.json"
    if pj.is_file():
        try:
            d = json.loads(pj.read_text())
        except json.JSONDecodeError as exc:
            raise AnimationInputError(f"'{pj}': not valid JSON ({exc})") from None
        from mtb_mbs.model.params import params_from_dict
        p = params_from_dict(d, source=str(pj))
        frame, elements, eps_v, src = p.frame, p.elements, float(p.friction.eps_v_m_per_s), "params.json"
    else:
        warnings.warn(f"results_dir '{path}': no params.json, using the default frame layout", stacklevel=2)
        frame, elements, eps_v = _layout_defaults()
        src = "defaults"
    n_e = int(elements.n_e)

    def opt(key, shape):
        if key not in data:
            return None
        a = np.asarray(data[key], dtype=float)
        if a.shape != shape:
            raise AnimationInputError(f"'{ts}': key '{key}' has shape {a.shape}, expected {shape}")
        return a

    return Results(path=path, t=t, q=q, F_N=opt("F_N", (nt, 4, n_e)), v_rel=opt("v_rel", (nt, 4, n_e, 2)),
                   F_brake=opt("F_brake", (nt,)), frame=frame, elements=elements, eps_v_m_per_s=eps_v,
                   params_source=src)


# --------------------------------------------------------------------------- kinematics
def _corner_positions(frame) -> np.ndarray:
    from geometry.layout import corner_nominal_positions
    return np.asarray(corner_nominal_positions(frame), dtype=float)


@dataclass(frozen=True)
class BeamSpec:
    """One beam: clamped to corner i at body point r_i and to corner j at body point r_j."""

    name: str
    i: int
    j: int
    r_i: np.ndarray   # (2,) body coordinates (xi, eta) on magnet i
    r_j: np.ndarray
    section: object   # geometry.layout.BeamSection


def beam_specs(frame) -> list[BeamSpec]:
    """Track rods 1–2 (front), 4–3 (rear); connecting beams 1–4 (left), 2–3 (right) (docs/architecture.md)."""
    front = np.array([1.0, 1.0, -1.0, -1.0])
    left = np.array([1.0, -1.0, -1.0, 1.0])
    tr = np.column_stack([front * frame.track_rod_attach_xi_m, -left * frame.track_rod_attach_eta_m])
    cb = np.column_stack([-front * frame.conn_beam_attach_xi_m, -left * frame.conn_beam_attach_eta_m])
    return [
        BeamSpec("track_rod_front", 0, 1, tr[0], tr[1], frame.track_rod),
        BeamSpec("track_rod_rear", 3, 2, tr[3], tr[2], frame.track_rod),
        BeamSpec("conn_beam_left", 0, 3, cb[0], cb[3], frame.conn_beam),
        BeamSpec("conn_beam_right", 1, 2, cb[1], cb[2], frame.conn_beam),
    ]


def corner_world_poses(frame, q: np.ndarray, scale: float) -> np.ndarray:
    """World (x, y, yaw) of the magnets, (..., 4, 3): X_k + scale*(x_k, y_k), scale*psi_k."""
    q = np.asarray(q, dtype=float)
    out = scale * q
    out[..., :2] += _corner_positions(frame)
    return out


def _rot(psi):
    c, s = np.cos(psi), np.sin(psi)
    return c, s


def _body_to_world(pose: np.ndarray, r: np.ndarray) -> np.ndarray:
    """pose (..., 3) = (X, Y, psi), r (2,) body point -> world (..., 2), exact rigid kinematics."""
    c, s = _rot(pose[..., 2])
    return np.stack([pose[..., 0] + c * r[0] - s * r[1], pose[..., 1] + s * r[0] + c * r[1]], axis=-1)


def beam_centerline(frame, beam: BeamSpec, poses: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Deformed centre line (..., ns, 2) at s in [0, 1] from the magnet poses (..., 4, 3).

    Linear axial, cubic Hermite lateral interpolation of the end displacements;
    the end slopes equal the clamping magnets' yaws (see module docstring).
    """
    s = np.asarray(s, dtype=float)
    X = _corner_positions(frame)
    A0 = X[beam.i] + beam.r_i
    B0 = X[beam.j] + beam.r_j
    L = float(np.hypot(*(B0 - A0)))
    e1 = (B0 - A0) / L
    e2 = np.array([-e1[1], e1[0]])
    A = _body_to_world(poses[..., beam.i, :], beam.r_i)
    B = _body_to_world(poses[..., beam.j, :], beam.r_j)
    dA, dB = A - A0, B - B0
    ua, ub = dA @ e1, dB @ e1
    wa, wb = dA @ e2, dB @ e2
    th_a, th_b = poses[..., beam.i, 2], poses[..., beam.j, 2]
    H1 = 1 - 3 * s**2 + 2 * s**3
    H2 = s - 2 * s**2 + s**3
    H3 = 3 * s**2 - 2 * s**3
    H4 = s**3 - s**2
    ex = lambda a: np.asarray(a)[..., None]  # noqa: E731
    u = (1 - s) * ex(ua) + s * ex(ub)
    w = H1 * ex(wa) + H2 * L * ex(th_a) + H3 * ex(wb) + H4 * L * ex(th_b)
    xl = s * L + u
    return A0 + xl[..., None] * e1 + w[..., None] * e2


def default_scale(frame, q: np.ndarray, peak_fraction: float = DEFAULT_PEAK_FRACTION) -> float:
    """Scale so that the peak displacement of a magnet end, max |(x_k, y_k ± psi_k L/2)|, is peak_fraction·L.

    Peaks below MIN_VISIBLE_AMPLITUDE_M (1 µm) count as 1 µm: numerical noise of a decayed
    vibration is not blown up to a visible motion.
    """
    q = np.asarray(q, dtype=float)
    L = float(frame.magnet_length_m)
    ends = []
    for sgn in (1.0, -1.0):
        ends.append(np.hypot(q[..., 0], q[..., 1] + sgn * 0.5 * L * q[..., 2]))
    peak = float(np.max(ends)) if q.size else 0.0
    if not math.isfinite(peak):
        peak = 0.0
    return peak_fraction * L / max(peak, MIN_VISIBLE_AMPLITUDE_M)


# --------------------------------------------------------------------------- meshes
def _meshes(frame, elements):
    """Magnet, element, rail and beam-segment meshes from geometry.meshes (body coordinates)."""
    from geometry import meshes as gm
    try:
        magnet = gm.magnet_mesh(frame, elements)     # element height sets the coil body's bottom
    except TypeError:
        magnet = gm.magnet_mesh(frame)
    elems = list(gm.element_meshes(frame, elements))
    return gm, magnet, elems


def _centred_along_x(mesh, z_centre=None):
    """Vertices/faces of a beam-like mesh, centred in x and y, its longest horizontal axis along x."""
    v = np.asarray(mesh.vertices, dtype=float).copy()
    f = np.asarray(mesh.faces, dtype=np.int64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    ext = hi - lo
    if ext[1] > ext[0] and ext[1] >= ext[2]:      # beam along y: rotate onto x
        v = v[:, [1, 0, 2]] * np.array([1.0, -1.0, 1.0])
    elif ext[2] > ext[0] and ext[2] > ext[1]:     # beam along z: rotate onto x
        v = v[:, [2, 1, 0]] * np.array([1.0, 1.0, -1.0])
        f = f[:, ::-1]
    lo, hi = v.min(axis=0), v.max(axis=0)
    c = 0.5 * (lo + hi)
    v[:, 0] -= c[0]
    v[:, 1] -= c[1]
    if z_centre is not None and abs(c[2]) <= 1e-9 + 1e-6 * float(np.max(hi - lo)):
        v[:, 2] += z_centre - c[2]
    return v, f


# --------------------------------------------------------------------------- animation data
@dataclass
class AnimationData:
    """Everything embedded in the HTML, before serialization (world coordinates, SI)."""

    t0: float
    t1: float
    fps: int
    scale: float
    color_by: str
    frame_times: np.ndarray                      # (nf,) simulation time of each frame
    poses: np.ndarray                            # (nf, 4, 3) amplified magnet poses (X, Y, yaw)
    transforms: dict = field(default_factory=dict)   # path -> (position (nf,3), quaternion xyzw (nf,4))
    colors: dict = field(default_factory=dict)       # path -> rgb (nf,3)
    statics: list = field(default_factory=list)      # (path, vertices, faces, rgb int, opacity, matrix 4x4)
    movers: list = field(default_factory=list)       # (path, vertices, faces, rgb int, opacity)
    color_range: tuple = (0.0, 1.0)
    extent_m: float = 3.0                            # overall length of the frame (camera distance)
    q_ref: np.ndarray = field(default_factory=lambda: np.zeros((4, 3)))   # displayed = q_ref + scale (q - q_ref)
    amplify: str = "vibration"

    @property
    def n_frames(self) -> int:
        return int(self.frame_times.size)


def _yaw_quat(psi: np.ndarray) -> np.ndarray:
    """three.js quaternion (x, y, z, w) of a rotation psi about z."""
    psi = np.asarray(psi, dtype=float)
    z = np.zeros_like(psi)
    return np.stack([z, z, np.sin(0.5 * psi), np.cos(0.5 * psi)], axis=-1)


def _check_window(res: Results, t0, t1, fps):
    tmin, tmax = float(res.t[0]), float(res.t[-1])
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer, float)) or not math.isfinite(fps) \
            or int(fps) != fps or not (FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise AnimationInputError(f"fps = {fps!r}: must be an integer in [{FPS_RANGE[0]}, {FPS_RANGE[1]}]")
    t0 = tmin if t0 is None else float(t0)
    t1 = tmax if t1 is None else float(t1)
    tol = 1e-9 * max(1.0, abs(tmax))
    if not math.isfinite(t0) or not (tmin - tol <= t0 <= tmax + tol):
        raise AnimationInputError(f"t0 = {t0!r}: must lie in the stored time range [{tmin:g}, {tmax:g}] s")
    if not math.isfinite(t1) or not (tmin - tol <= t1 <= tmax + tol):
        raise AnimationInputError(f"t1 = {t1!r}: must lie in the stored time range [{tmin:g}, {tmax:g}] s")
    if t0 >= t1:
        raise AnimationInputError(f"t0 = {t0!r} >= t1 = {t1!r}: the time window must have t0 < t1")
    n = max(1, int(round((t1 - t0) * fps)))   # a window shorter than a frame gives one frame
    return t0, t1, int(fps), n


def _interp(t_new, t, a):
    """Linear interpolation of a (nt, ...) onto t_new."""
    flat = a.reshape(a.shape[0], -1)
    out = np.empty((t_new.size, flat.shape[1]))
    for c in range(flat.shape[1]):
        out[:, c] = np.interp(t_new, t, flat[:, c])
    return out.reshape((t_new.size,) + a.shape[1:])


_STICK_RGB = np.array([0.15, 0.70, 0.25])
_SLIP_RGB = np.array([0.90, 0.30, 0.10])
_PLAIN_RGB = np.array([0.75, 0.35, 0.20])
_MAGNET_RGB = 0x8090A0
_MAGNET_OPACITY = 0.55   # see-through, so that the coloured brake elements below stay visible
_RAIL_RGB = 0x707070
_BEAM_RGB = 0xD0A020


def _element_colors(res: Results, frame_times, color_by):
    """(nf, 4, n_e, 3) rgb and the colour range used."""
    n_e = int(res.elements.n_e)
    if color_by not in COLOR_MODES:
        raise AnimationInputError(f"color_by = {color_by!r}: must be one of {list(COLOR_MODES)}")
    missing = ("F_N" if color_by == "normal_force" and res.F_N is None else
               "v_rel" if color_by == "stick_slip" and res.v_rel is None else
               "params.json (eps_v)" if color_by == "stick_slip" and res.eps_v_m_per_s is None else None)
    if missing:   # optional data absent: uniform colour rather than no animation at all
        warnings.warn(f"color_by = {color_by!r}: '{res.path}' has no {missing}; elements drawn in one colour",
                      stacklevel=3)
        return np.broadcast_to(_PLAIN_RGB, (frame_times.size, 4, n_e, 3)).copy(), (0.0, 0.0)
    if color_by == "normal_force":
        F = _interp(frame_times, res.t, res.F_N)
        fmax = float(np.max(F)) if F.size else 0.0
        fmax = fmax if fmax > 0 else 1.0
        from matplotlib import colormaps
        rgb = colormaps["plasma"](np.clip(F / fmax, 0.0, 1.0))[..., :3]
        return rgb, (0.0, fmax)
    if color_by == "stick_slip":
        idx = np.clip(np.searchsorted(res.t, frame_times), 0, res.t.size - 1)
        idx_prev = np.clip(idx - 1, 0, res.t.size - 1)
        nearer = np.where(np.abs(res.t[idx_prev] - frame_times) < np.abs(res.t[idx] - frame_times), idx_prev, idx)
        speed = np.hypot(res.v_rel[nearer, ..., 0], res.v_rel[nearer, ..., 1])
        stick = speed < 2.0 * res.eps_v_m_per_s
        rgb = np.where(stick[..., None], _STICK_RGB, _SLIP_RGB)
        return rgb.reshape(frame_times.size, 4, n_e, 3), (0.0, 2.0 * res.eps_v_m_per_s)
    raise AnimationInputError(f"color_by = {color_by!r}: must be one of {list(COLOR_MODES)}")


def _check_scale(scale):
    if scale is None:
        return None
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise AnimationInputError(f"scale = {scale!r}: must be a number > 0") from None
    if not math.isfinite(s) or s <= 0:
        raise AnimationInputError(f"scale = {scale!r}: must be a finite number > 0")
    return s


def amplified(q: np.ndarray, q_ref: np.ndarray, scale: float) -> np.ndarray:
    """Displayed corner coordinates q_ref + scale·(q − q_ref) (q_ref = 0: plain amplification)."""
    return q_ref + scale * (np.asarray(q, dtype=float) - q_ref)


def _reference(res: Results, t0, t1, amplify):
    """q_ref (4,3): the window mean of q for amplify='vibration', zero for 'displacement'."""
    if amplify not in AMPLIFY_MODES:
        raise AnimationInputError(f"amplify = {amplify!r}: must be one of {list(AMPLIFY_MODES)}")
    win = (res.t >= t0) & (res.t <= t1)
    qw = res.q[win] if np.count_nonzero(win) >= 2 else _interp(np.linspace(t0, t1, 50), res.t, res.q)
    q_ref = qw.mean(axis=0) if amplify == "vibration" else np.zeros((4, 3))
    return q_ref, qw


def build_animation(results, t0=None, t1=None, scale=None, fps=30, color_by="normal_force",
                    n_seg: int = N_SEG_DEFAULT, amplify: str = "vibration") -> AnimationData:
    """Python-side animation: frame times t0 + j/fps (j < round((t1−t0)·fps)), body transforms, colours.

    Displayed corner motion q_ref + scale·(q − q_ref): amplify='vibration' takes q_ref = mean of q over
    the window (the static deflection is shown true to size, the vibration amplified), 'displacement'
    q_ref = 0 (the whole displacement from the nominal position amplified).
    """
    res = results if isinstance(results, Results) else load_results(results)
    if color_by not in COLOR_MODES:
        raise AnimationInputError(f"color_by = {color_by!r}: must be one of {list(COLOR_MODES)}")
    scale = _check_scale(scale)
    t0, t1, fps, nf = _check_window(res, t0, t1, fps)
    frame, elements = res.frame, res.elements
    ft = t0 + np.arange(nf) / fps
    ft[-1] = min(ft[-1], float(res.t[-1]))
    q_ref, qw = _reference(res, t0, t1, amplify)
    if scale is None:
        scale = default_scale(frame, qw - q_ref)
    q = _interp(ft, res.t, res.q)
    poses = corner_world_poses(frame, amplified(q, q_ref, scale), 1.0)
    rgb, crange = _element_colors(res, ft, color_by)
    data = AnimationData(t0=t0, t1=t1, fps=fps, scale=scale, color_by=color_by, frame_times=ft, poses=poses,
                         color_range=crange, extent_m=float(frame.magnet_pitch_m + frame.magnet_length_m),
                         q_ref=q_ref, amplify=amplify)

    gm, magnet, elems = _meshes(frame, elements)
    mz = np.asarray(magnet.vertices)[:, 2]
    z_mid = 0.5 * (float(mz.min()) + float(mz.max()))
    # magnets (move) and their elements (children: static relative to the magnet, coloured per frame)
    zeros = np.zeros((nf, 1))
    for k in range(4):
        path = f"{_ROOT}/magnet{k + 1}"
        data.movers.append((path + "/body", np.asarray(magnet.vertices), np.asarray(magnet.faces), _MAGNET_RGB,
                            _MAGNET_OPACITY))
        data.transforms[path] = (np.hstack([poses[:, k, :2], zeros]), _yaw_quat(poses[:, k, 2]))
        for e, em in enumerate(elems):
            epath = f"{path}/element{e}"
            data.movers.append((epath, np.asarray(em.vertices), np.asarray(em.faces), 0xFFFFFF, 1.0))
            data.colors[epath] = rgb[:, k, e, :]
    # rails: static, centred on the rail-head centre lines
    X = _corner_positions(frame)
    rail_len = float(frame.magnet_pitch_m + frame.magnet_length_m + 2.0)
    rail = gm.rail_mesh(rail_len)
    for side, y in (("left", X[0, 1]), ("right", X[1, 1])):
        m = np.eye(4)
        m[1, 3] = y
        data.statics.append((f"{_ROOT}/rail_{side}", np.asarray(rail.vertices), np.asarray(rail.faces),
                             _RAIL_RGB, 1.0, m))
    # beams: n_seg rigid segments along the chords of the deformed centre line
    s = np.linspace(0.0, 1.0, n_seg + 1)
    for b in beam_specs(frame):
        P = beam_centerline(frame, b, poses, s)                 # (nf, n_seg+1, 2)
        L = float(np.hypot(*((X[b.j] + b.r_j) - (X[b.i] + b.r_i))))
        v, f = _centred_along_x(gm.beam_mesh(L / n_seg, b.section), z_centre=z_mid)
        for j in range(n_seg):
            mid = 0.5 * (P[:, j] + P[:, j + 1])
            d = P[:, j + 1] - P[:, j]
            ang = np.arctan2(d[:, 1], d[:, 0])
            path = f"{_ROOT}/{b.name}/seg{j}"
            data.movers.append((path + "/body", v, f, _BEAM_RGB, 1.0))
            data.transforms[path] = (np.hstack([mid, zeros]), _yaw_quat(ang))
    return data


# --------------------------------------------------------------------------- serialization
def _f32(a) -> "object":
    import umsgpack
    return umsgpack.Ext(0x17, np.ascontiguousarray(np.asarray(a, dtype=np.float32).reshape(-1)).tobytes())


def _commands(data: AnimationData) -> list[dict]:
    with warnings.catch_warnings():   # meshcat/__init__ imports its zmq server (pyzmq deprecation warning)
        warnings.simplefilter("ignore", DeprecationWarning)
        from meshcat.commands import SetObject, SetProperty, SetTransform
        from meshcat.geometry import MeshPhongMaterial, TriangularMeshGeometry
        from meshcat.path import Path as MPath

    def mpath(p):
        return MPath(tuple(x for x in p.split("/") if x))

    cmds = []
    # background, helpers, camera
    cmds.append(SetProperty("top_color", [1.0, 1.0, 1.0], mpath("/Background")).lower())
    cmds.append(SetProperty("bottom_color", [0.93, 0.95, 0.98], mpath("/Background")).lower())
    cmds.append(SetProperty("visible", False, mpath("/Grid")).lower())
    cmds.append(SetProperty("visible", False, mpath("/Axes")).lower())
    for path, v, f, rgb, op, m in data.statics:
        cmds.append(SetObject(TriangularMeshGeometry(v, f), MeshPhongMaterial(color=int(rgb), opacity=op),
                              mpath(path)).lower())
        cmds.append(SetTransform(m, mpath(path)).lower())
    for path, v, f, rgb, op in data.movers:
        cmds.append(SetObject(TriangularMeshGeometry(v, f), MeshPhongMaterial(color=int(rgb), opacity=op),
                              mpath(path)).lower())
    # initial transforms (frame 0) so that the scene is right before the animation starts
    for path, (pos, quat) in data.transforms.items():
        m = _matrix(pos[0], quat[0])
        cmds.append(SetTransform(m, mpath(path)).lower())
    # camera: oblique view from front-right above; meshcat's camera frame is rotated (y up)
    size = max(float(data.extent_m), 0.5)
    cw = np.array([0.80, -0.70, 0.72]) * size        # world position of the camera, looking at the origin
    cam = [float(cw[0]), float(cw[2]), float(-cw[1])]  # meshcat's camera frame is rotated: (x, z, -y)
    cmds.append(SetProperty("position", cam, mpath("/Cameras/default/rotated/<object>")).lower())

    frames = np.arange(data.n_frames, dtype=np.float32)
    anims = []
    for path, (pos, quat) in data.transforms.items():
        anims.append({"path": path, "clip": {"fps": data.fps, "name": "default", "tracks": [
            {"name": ".position", "type": "vector3", "times": _f32(frames), "values": _f32(pos)},
            {"name": ".quaternion", "type": "quaternion", "times": _f32(frames), "values": _f32(quat)},
        ]}})
    for path, rgb in data.colors.items():
        anims.append({"path": path + "/<object>", "clip": {"fps": data.fps, "name": "default", "tracks": [
            {"name": ".material.color", "type": "color", "times": _f32(frames), "values": _f32(rgb)},
        ]}})
    cmds.append({"type": "set_animation", "animations": anims,
                 "options": {"play": True, "repetitions": 1000000}, "path": ""})
    return cmds


def _matrix(pos, quat) -> np.ndarray:
    x, y, z, w = quat
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = pos
    return m


def _viewer_js() -> str:
    import importlib.util
    spec = importlib.util.find_spec("meshcat")
    if spec is None or spec.origin is None:
        raise ImportError("meshcat is not installed (pip install meshcat)")
    p = Path(spec.origin).parent / "viewer" / "dist" / "main.min.js"
    if not p.is_file():
        raise FileNotFoundError(f"meshcat viewer bundle not found at {p}")
    return p.read_text(encoding="utf-8")


_BOOT_JS = r"""
(function () {
  function bytes(s) { var b = atob(s), u = new Uint8Array(b.length);
    for (var i = 0; i < b.length; i++) u[i] = b.charCodeAt(i); return u; }
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  var cmds = document.getElementById("mtb-commands").textContent.trim().split(/\s+/);
  for (var i = 0; i < cmds.length; i++) if (cmds[i].length) viewer.handle_command_bytearray(bytes(cmds[i]));
  var meta = JSON.parse(document.getElementById("%META_ID%").textContent);
  function applyHash() {
    var h = window.location.hash.replace(/^#/, ""), m, frame = null;
    if ((m = /(?:^|&)frame=([0-9.eE+-]+)/.exec(h))) frame = parseFloat(m[1]);
    else if ((m = /(?:^|&)t=([0-9.eE+-]+)/.exec(h))) frame = (parseFloat(m[1]) - meta.t0) * meta.fps;
    if (frame === null || !isFinite(frame)) return;
    frame = Math.max(0, Math.min(meta.n_frames - 1, frame));
    viewer.animator.pause();
    viewer.animator.seek(frame / meta.fps);
    viewer.animator.display_progress(frame / meta.fps);
  }
  if (/(?:^|&)nogui(?:&|$)/.test(window.location.hash.replace(/^#/, ""))) {
    var st = document.createElement("style");
    st.textContent = ".dg.ac, .dg.main, #mtb-info { display: none !important; }";
    document.head.appendChild(st);
  }
  applyHash();
  window.addEventListener("hashchange", applyHash);
  var info = document.getElementById("mtb-info");
  info.textContent = meta.title;
})();
"""


def _html(data: AnimationData, title: str) -> str:
    import umsgpack
    blobs = [base64.b64encode(umsgpack.packb(c)).decode("ascii") for c in _commands(data)]
    meta = {
        "format": "mtb-mbs-animation/1", "title": title, "t0": data.t0, "t1": data.t1, "fps": data.fps,
        "n_frames": data.n_frames, "scale": data.scale, "color_by": data.color_by,
        "amplify": data.amplify, "q_ref": np.asarray(data.q_ref).tolist(),
        "color_range": list(data.color_range), "frame_time_first": float(data.frame_times[0]),
        "frame_time_last": float(data.frame_times[-1]),
        "bodies": sorted(data.transforms), "colored": sorted(data.colors),
    }
    meta_s = json.dumps(meta).replace("</", "<\\/")
    js = _viewer_js()
    if "</script" in js.lower():
        raise RuntimeError("meshcat viewer bundle contains '</script', cannot inline it")
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset=\"utf-8\"><title>" + _esc(title) + "</title>\n"
        "<style>body{margin:0;font-family:sans-serif}#meshcat-pane{width:100vw;height:100vh;overflow:hidden}"
        "#mtb-info{position:absolute;left:8px;bottom:8px;font-size:12px;color:#333;"
        "background:rgba(255,255,255,.7);padding:2px 6px}</style>\n</head>\n<body>\n"
        "<div id=\"meshcat-pane\"></div><div id=\"mtb-info\"></div>\n"
        f"<script type=\"application/json\" id=\"{META_ID}\">{meta_s}</script>\n"
        "<script type=\"text/plain\" id=\"mtb-commands\">\n" + "\n".join(blobs) + "\n</script>\n"
        "<script>\n" + js + "\n</script>\n"
        "<script>" + _BOOT_JS.replace("%META_ID%", META_ID) + "</script>\n"
        "</body>\n</html>\n"
    )


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def export_animation(results_dir, out_html=None, t0=None, t1=None, scale=None, fps=30,
                     color_by="normal_force", amplify="vibration") -> Path:
    """Write a self-contained meshcat HTML of the run's vibration; returns its path.

    Default out_html: RESULTS_DIR/animation.html; default window: the whole run;
    default scale: peak amplified magnet-end displacement = 5 % of the magnet length;
    amplify: 'vibration' (about the window mean, default) or 'displacement' (about nominal).
    """
    res = load_results(results_dir)
    data = build_animation(res, t0=t0, t1=t1, scale=scale, fps=fps, color_by=color_by, amplify=amplify)
    out = Path(out_html) if out_html is not None else res.path / "animation.html"
    if out.exists() and out.is_dir():
        raise AnimationInputError(f"out_html '{out}': is a directory")
    if not out.parent.is_dir():
        raise AnimationInputError(f"out_html '{out}': directory '{out.parent}' does not exist")
    what = "vibration about the mean" if data.amplify == "vibration" else "displacement"
    title = (f"mtb-mbs {res.path.name}: t = {data.t0:.3f}–{data.t1:.3f} s, {data.fps} fps, "
             f"{what} x{data.scale:.3g}, colour: {data.color_by.replace('_', ' ')}")
    if data.color_by == "normal_force":
        title += f" (0–{data.color_range[1]:.4g} N)"
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(_html(data, title), encoding="utf-8")
    os.replace(tmp, out)
    return out


def read_animation_html(path) -> dict:
    """Decode an exported HTML: {'meta': dict, 'commands': list, 'tracks': {path: {name: (times, values)}}}.

    times are in frames (three.js AnimationClip convention), values reshaped (n, item_size).
    """
    import umsgpack
    text = Path(path).read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="' + META_ID + r'">(.*?)</script>', text, re.S)
    c = re.search(r'<script type="text/plain" id="mtb-commands">(.*?)</script>', text, re.S)
    if not (m and c):
        raise AnimationInputError(f"'{path}': not an mtb-mbs animation HTML")
    meta = json.loads(m.group(1))
    cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in c.group(1).split()]
    tracks = {}
    size = {"vector3": 3, "quaternion": 4, "color": 3}
    for cmd in cmds:
        if cmd.get("type") != "set_animation":
            continue
        for a in cmd["animations"]:
            d = tracks.setdefault(a["path"], {})
            for tr in a["clip"]["tracks"]:
                times = np.frombuffer(tr["times"].data, dtype=np.float32)
                vals = np.frombuffer(tr["values"].data, dtype=np.float32).reshape(-1, size[tr["type"]])
                d[tr["name"]] = (times, vals)
    return {"meta": meta, "commands": cmds, "tracks": tracks}


# --------------------------------------------------------------------------- spectra / ODS
def _uniform(t, x):
    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t)))
    n = int(np.floor((t[-1] - t[0]) / dt)) + 1
    tu = t[0] + dt * np.arange(n)
    return tu, _interp(tu, t, np.asarray(x, dtype=float)), dt


def dominant_frequency(t, x, f_min_hz: float | None = None) -> float:
    """Frequency (Hz) of the largest spectral peak of x(t) (Hann window, mean removed, parabolic refinement).

    x may be (nt,) or (nt, ...): the power spectra of all columns are summed.
    f_min_hz (default 2/T) excludes the slow drift.
    """
    tu, xu, dt = _uniform(t, x)
    xu = xu.reshape(xu.shape[0], -1)
    n = xu.shape[0]
    if n < 8:
        raise AnimationInputError(f"dominant_frequency: {n} samples, need at least 8")
    xu = xu - xu.mean(axis=0)
    # remove a linear trend as well (slow drift)
    s = np.linspace(-1, 1, n)[:, None]
    xu = xu - s * (s * xu).sum(axis=0) / (s * s).sum()
    win = np.hanning(n)[:, None]
    P = (np.abs(np.fft.rfft(xu * win, axis=0)) ** 2).sum(axis=1)
    f = np.fft.rfftfreq(n, dt)
    T = n * dt
    f_min = 2.0 / T if f_min_hz is None else float(f_min_hz)
    ok = f >= f_min
    ok[-1] = False
    if not np.any(ok) or not np.any(P[ok] > 0):
        raise AnimationInputError("dominant_frequency: signal has no oscillating content above "
                                  f"{f_min:g} Hz")
    i = int(np.flatnonzero(ok)[np.argmax(P[ok])])
    if 0 < i < P.size - 1 and P[i - 1] > 0 and P[i + 1] > 0:
        a, b, c = np.log(P[i - 1]), np.log(P[i]), np.log(P[i + 1])
        den = a - 2 * b + c
        delta = 0.5 * (a - c) / den if den != 0 else 0.0
        return float((i + np.clip(delta, -0.5, 0.5)) / T)
    return float(f[i])


def operating_deflection_shape(t, q, f_hz: float | None = None, signal=None):
    """Operating deflection shape of q (nt,4,3) at f_hz: least-squares fit q ≈ a + Re(Q e^{i 2π f t}).

    f_hz defaults to the dominant frequency of `signal` (e.g. F_brake) or, if
    None, of the corner yaws q[..., 2]. Returns (f_hz, Q (4,3) complex).
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if f_hz is None:
        f_hz = dominant_frequency(t, q[..., 2] if signal is None else signal)
    w = 2 * np.pi * f_hz
    A = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(A, q.reshape(t.size, -1), rcond=None)
    Q = (coef[1] - 1j * coef[2]).reshape(q.shape[1:])
    return float(f_hz), Q


# --------------------------------------------------------------------------- contact sheet
def _outline(mesh) -> np.ndarray:
    """Top-view rectangle (5, 2) of a mesh's x–y bounds (body coordinates)."""
    v = np.asarray(mesh.vertices)
    (x0, y0), (x1, y1) = v[:, :2].min(axis=0), v[:, :2].max(axis=0)
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])


def _draw_top(ax, frame, poses, magnet_ol, elem_ols, elem_rgb=None, nominal=True, n_s=21, lw=1.5, ghost=False):
    """Top view: nominal frame (grey dashed), magnets with elements, deformed beams; ghost = outlines only."""
    X = _corner_positions(frame)
    s = np.linspace(0, 1, n_s)
    zero = np.column_stack([X, np.zeros(4)])
    if nominal:
        for k in range(4):
            c = _transform_pts(zero[k], magnet_ol)
            ax.plot(c[:, 0], c[:, 1], color="0.75", lw=0.8, ls="--")
        for b in beam_specs(frame):
            P = beam_centerline(frame, b, zero, s)
            ax.plot(P[:, 0], P[:, 1], color="0.75", lw=0.8, ls="--")
    if ghost:
        for k in range(4):
            c = _transform_pts(poses[k], magnet_ol)
            ax.plot(c[:, 0], c[:, 1], color="#2060c0", lw=0.9, ls=":")
        for b in beam_specs(frame):
            P = beam_centerline(frame, b, poses, s)
            ax.plot(P[:, 0], P[:, 1], color="#2060c0", lw=1.0, ls=":")
        return
    for k in range(4):
        c = _transform_pts(poses[k], magnet_ol)
        ax.fill(c[:, 0], c[:, 1], color="#8090a0", alpha=0.35, lw=0)
        ax.plot(c[:, 0], c[:, 1], color="#405060", lw=1.0)
        for e, ol in enumerate(elem_ols):
            ce = _transform_pts(poses[k], ol)
            col = elem_rgb[k, e] if elem_rgb is not None else "#c05030"
            ax.fill(ce[:, 0], ce[:, 1], color=col, lw=0)
    for b in beam_specs(frame):
        P = beam_centerline(frame, b, poses, s)
        ax.plot(P[:, 0], P[:, 1], color="#b08010", lw=lw)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _end_weights(frame) -> np.ndarray:
    """Weights (12,) turning q into magnet-end displacement magnitudes (x, y: 1; psi: L/2)."""
    return np.tile([1.0, 1.0, 0.5 * float(frame.magnet_length_m)], 4)


def _transform_pts(pose, pts):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]])


def contact_sheet(results_dir, out_png=None, t0=None, t1=None, scale=None, n_frames: int = 4,
                  color_by="normal_force", screenshot: bool = False, dpi: int = 110,
                  amplify: str = "vibration") -> Path:
    """PNG for reports: top views of the amplified deformed frame at n_frames times in [t0, t1],
    the operating deflection shape at the dominant frequency of the corner yaws,
    the spectrum, and optionally a headless-Chromium screenshot of the 3D HTML.
    """
    from matplotlib.figure import Figure   # no pyplot: works headless, leaves the user's backend alone
    from matplotlib.image import imread

    res = load_results(results_dir)
    if isinstance(n_frames, bool) or not isinstance(n_frames, (int, np.integer)) or not 1 <= n_frames <= 12:
        raise AnimationInputError(f"n_frames = {n_frames!r}: must be an integer in [1, 12]")
    if color_by not in COLOR_MODES:
        raise AnimationInputError(f"color_by = {color_by!r}: must be one of {list(COLOR_MODES)}")
    scale = _check_scale(scale)
    t0, t1, _, _ = _check_window(res, t0, t1, FPS_RANGE[1])
    out = Path(out_png) if out_png is not None else res.path / "contact_sheet.png"
    win = (res.t >= t0) & (res.t <= t1)
    tw, qw = res.t[win], res.q[win]
    q_ref, _ = _reference(res, t0, t1, amplify)
    if scale is None:
        scale = default_scale(res.frame, qw - q_ref)
    times = np.linspace(t0, t1, n_frames)
    poses = corner_world_poses(res.frame, amplified(_interp(times, res.t, res.q), q_ref, scale), 1.0)
    rgb, crange = _element_colors(res, times, color_by)

    gm, magnet, elems = _meshes(res.frame, res.elements)
    mol = _outline(magnet)
    eols = [_outline(m) for m in elems]

    # ODS at the dominant frequency of the corner yaws: the vibration itself (the summed brake
    # force is dominated by its slow trend and misses the antisymmetric frame modes)
    sig = None
    ods = None
    try:
        f_d, Q = operating_deflection_shape(tw, qw, signal=sig)
        ods = (f_d, Q)
    except (AnimationInputError, np.linalg.LinAlgError):
        pass

    shot = None
    if screenshot:
        exe = find_chromium()
        if exe is not None:
            with tempfile.TemporaryDirectory() as td:
                h = export_animation(res.path, Path(td) / "a.html", t0=t0, t1=t1, scale=scale, color_by=color_by,
                                     amplify=amplify)
                png = screenshot_html(h, Path(td) / "s.png", t=t0, chromium=exe)
                shot = imread(png)

    n_extra = 2 + (shot is not None)
    ncol = min(4, n_frames + n_extra)
    nrow = int(math.ceil((n_frames + n_extra) / ncol))
    fig = Figure(figsize=(4.2 * ncol + 0.6, 3.6 * nrow), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False)
    axes = axes.ravel()
    for a in axes:
        a.set_visible(False)
    for i, ti in enumerate(times):
        ax = axes[i]
        ax.set_visible(True)
        _draw_top(ax, res.frame, poses[i], mol, eols, elem_rgb=rgb[i])
        ax.set_title(f"t = {ti:.3f} s (x{scale:.3g})", fontsize=9)
    ax = axes[n_frames]
    ax.set_visible(True)
    if ods is not None:
        f_d, Q = ods
        amp = np.abs(Q)
        s_ods = default_scale(res.frame, amp[None]) if np.max(amp) > 0 else 1.0
        # phase of the largest real part first, then a quarter period later (dotted)
        ph0 = -float(np.angle(Q.reshape(-1)[np.argmax(np.abs(Q.reshape(-1) * _end_weights(res.frame)))]))
        for ph, ghost in ((ph0, False), (ph0 + 0.5 * np.pi, True)):
            p = corner_world_poses(res.frame, np.real(Q * np.exp(1j * ph)), s_ods)
            _draw_top(ax, res.frame, p, mol, eols, nominal=not ghost, ghost=ghost)
        ax.set_title(f"ODS at {f_d:.2f} Hz (solid; dotted a quarter period later), x{s_ods:.3g}", fontsize=9)
    else:
        ax.text(0.5, 0.5, "no oscillation found\nin the window", ha="center", va="center", transform=ax.transAxes)
        ax.set_title("operating deflection shape", fontsize=9)
    ax = axes[n_frames + 1]
    ax.set_visible(True)
    try:
        sigs = [("F_brake", sig)] if sig is not None else [("yaw ψ1..4", qw[..., 2])]
        for name, x in sigs:
            tu, xu, dt = _uniform(tw, x)
            xu = xu.reshape(xu.shape[0], -1)
            xu = xu - xu.mean(axis=0)
            P = (np.abs(np.fft.rfft(xu * np.hanning(xu.shape[0])[:, None], axis=0)) ** 2).sum(axis=1)
            f = np.fft.rfftfreq(xu.shape[0], dt)
            ax.semilogy(f[1:], P[1:] + 1e-300, lw=0.8, label=name)
        if ods is not None:
            ax.axvline(ods[0], color="r", lw=0.8, ls="--", label=f"{ods[0]:.2f} Hz")
        ax.set_xlim(0, min(f[-1], 10 * ods[0]) if ods is not None else f[-1])
        pk = float(np.max(P[1:]))
        if pk > 0:
            ax.set_ylim(pk * 1e-8, pk * 10)
        ax.set_xlabel("f (Hz)")
        ax.set_ylabel("power (a.u.)")
        ax.legend(fontsize=7)
        ax.set_title("spectrum", fontsize=9)
    except Exception:  # spectrum is decoration only
        ax.set_visible(False)
    if shot is not None:
        ax = axes[n_frames + 2]
        ax.set_visible(True)
        ax.imshow(shot)
        ax.set_axis_off()
        ax.set_title(f"3D view at t = {t0:.3f} s", fontsize=9)
    if color_by == "normal_force":
        legend = f"element colour = normal force F_N, 0 … {crange[1]:.4g} N (plasma)"
    else:
        legend = f"element colour: stick (green) if |v_rel| < {crange[1]:.3g} m/s, slip (red)"
    what = "vibration about the window mean" if amplify == "vibration" else "displacement"
    fig.suptitle(f"{res.path.name}: {what} amplified x{scale:.3g}; {legend}", fontsize=10)
    if color_by == "normal_force" and crange[1] > 0:
        from matplotlib import colormaps
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize
        sm = ScalarMappable(norm=Normalize(0.0, crange[1]), cmap=colormaps["plasma"])
        fig.colorbar(sm, ax=list(axes[:n_frames]), fraction=0.02, pad=0.01, label="F_N (N)")
    fig.savefig(out, dpi=dpi)
    return out


# --------------------------------------------------------------------------- headless chromium
def find_chromium() -> str | None:
    """Path of a chromium executable (env MTB_CHROMIUM, chromium, chromium-browser, google-chrome), or None."""
    env = os.environ.get("MTB_CHROMIUM")
    if env and shutil.which(env):
        return shutil.which(env)
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        p = shutil.which(name)
        if p:
            return p
    return None


def screenshot_html(html, out_png, t: float | None = None, frame: int | None = None,
                    window=(800, 600), chromium: str | None = None, timeout_s: float = 90.0,
                    virtual_time_ms: int = 5000, hide_gui: bool = True) -> Path:
    """Headless Chromium (SwiftShader WebGL) screenshot of an exported HTML, paused at sim time t or frame.

    The URL fragment is #t=<s> or #frame=<n> (pause there), plus &nogui (hide controls and caption).
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("chromium not found (install it, e.g. apt-get install -y chromium)")
    html = Path(html).resolve()
    out = Path(out_png).resolve()
    url = html.as_uri()
    frag = []
    if frame is not None:
        frag.append(f"frame={int(frame)}")
    elif t is not None:
        frag.append(f"t={float(t)!r}")
    if hide_gui:
        frag.append("nogui")
    if frag:
        url += "#" + "&".join(frag)
    with tempfile.TemporaryDirectory(prefix="mtb-chromium-") as prof:
        cmd = [exe, "--headless", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
               "--disable-gpu", "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--hide-scrollbars", f"--user-data-dir={prof}",
               f"--virtual-time-budget={int(virtual_time_ms)}", f"--screenshot={out}",
               f"--window-size={int(window[0])},{int(window[1])}", url]
        if out.exists():
            out.unlink()
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout_s)
    if not out.is_file():
        raise RuntimeError(f"chromium wrote no screenshot (rc={proc.returncode}): "
                           f"{proc.stderr.decode(errors='replace')[-800:]}")
    return out
