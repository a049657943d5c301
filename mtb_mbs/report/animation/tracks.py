"""Track encoding of an animation: meshcat commands and per-frame transform /
colour tracks (msgpack, float32), inlined with the bundled viewer into one
self-contained HTML; reading an exported file back.
"""
from __future__ import annotations

import base64
import json
import re
import warnings
from pathlib import Path

import numpy as np

from mtb_mbs.report.animation.scene import (AnimationData, AnimationInputError, build_animation,
                                            colour_legend, load_results, META_ID)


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
    st.textContent = ".dg.ac, .dg.main, #mtb-info, #mtb-legend { display: none !important; }";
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
        "legend": colour_legend(data),
    }
    meta_s = json.dumps(meta).replace("</", "<\\/")
    js = _viewer_js()
    if "</script" in js.lower():
        raise RuntimeError("meshcat viewer bundle contains '</script', cannot inline it")
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset=\"utf-8\"><title>" + _esc(title) + "</title>\n"
        "<style>body{margin:0;font-family:sans-serif}#meshcat-pane{width:100vw;height:100vh;overflow:hidden}"
        "#mtb-info{position:absolute;left:8px;bottom:8px;font-size:12px;color:#333;"
        "background:rgba(255,255,255,.7);padding:2px 6px}"
        "#mtb-legend{position:absolute;right:8px;bottom:8px;font-size:12px;color:#333;"
        "background:rgba(255,255,255,.8);padding:4px 8px}</style>\n</head>\n<body>\n"
        "<div id=\"meshcat-pane\"></div><div id=\"mtb-info\"></div>\n" + _legend_html(meta["legend"]) + "\n"
        f"<script type=\"application/json\" id=\"{META_ID}\">{meta_s}</script>\n"
        "<script type=\"text/plain\" id=\"mtb-commands\">\n" + "\n".join(blobs) + "\n</script>\n"
        "<script>\n" + js + "\n</script>\n"
        "<script>" + _BOOT_JS.replace("%META_ID%", META_ID) + "</script>\n"
        "</body>\n</html>\n"
    )


def _legend_html(legend: dict) -> str:
    """The colour legend as a small HTML box (colour bar with its range, or swatches)."""
    if legend["kind"] == "colorbar":
        lo, hi = legend["range"]
        grad = ", ".join(legend["colors"])
        return ("<div id=\"mtb-legend\"><div>" + _esc(f"element colour: {legend['quantity']} [{legend['unit']}]")
                + "</div><div style=\"width:220px;height:12px;margin:3px 0;background:linear-gradient(to right, "
                + grad + ")\"></div><div style=\"display:flex;justify-content:space-between\"><span>"
                + f"{lo:.4g}</span><span>{0.5 * (lo + hi):.4g}</span><span>{hi:.4g}</span></div></div>")
    items = "".join(f"<div><span style=\"display:inline-block;width:12px;height:12px;margin-right:6px;"
                    f"background:{c}\"></span>{_esc(lab)}</div>" for lab, c in legend["entries"])
    return "<div id=\"mtb-legend\"><div>" + _esc(f"element colour: {legend['quantity']}") + "</div>" + items + "</div>"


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
    title = (f"mtb-mbs, {res.label}: t = {data.t0:.3f}–{data.t1:.3f} s, {data.fps} fps, "
             f"{what} x{data.scale:.3g}, colour: {data.color_by.replace('_', ' ')}")
    if data.color_by == "normal_force":
        title += f" (0–{data.color_range[1]:.4g} N)"
    from mtb_mbs.output import write_output_file

    return write_output_file(out, _html(data, title).encode("utf-8"), what="animation")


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
