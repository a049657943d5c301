"""Headless 3D vibration animation of a run (self-contained meshcat HTML),
contact sheets and browser screenshots (issue 6).

* :mod:`~mtb_mbs.report.animation.scene` — results directory input, rigid
  corner kinematics with amplification, beam centre lines, meshes and colours:
  :func:`build_animation` -> :class:`AnimationData` (the equations are in its
  docstring).
* :mod:`~mtb_mbs.report.animation.tracks` — track encoding: meshcat commands
  and per-frame transform/colour tracks in one HTML (:func:`export_animation`,
  :func:`read_animation_html`).
* :mod:`~mtb_mbs.report.animation.contact_sheet` — dominant frequency,
  operating deflection shape and the top-view contact sheet PNG
  (:func:`contact_sheet`).
* :mod:`~mtb_mbs.report.animation.screenshot` — headless Chromium screenshot
  of an exported HTML (:func:`screenshot_html`, :func:`find_chromium`).
"""
from mtb_mbs.report.animation.scene import (AMPLIFY_MODES, COLOR_MODES, AnimationData,
                                            AnimationInputError, Results, amplified,
                                            beam_centerline, beam_specs, build_animation,
                                            corner_world_poses, default_scale, load_results)
from mtb_mbs.report.animation.tracks import export_animation, read_animation_html
from mtb_mbs.report.animation.contact_sheet import (contact_sheet, dominant_frequency,
                                                    operating_deflection_shape)
from mtb_mbs.report.animation.screenshot import find_chromium, screenshot_html

__all__ = [
    "AnimationInputError", "Results", "AnimationData", "load_results", "default_scale",
    "beam_specs", "beam_centerline", "corner_world_poses", "amplified", "build_animation", "export_animation",
    "read_animation_html", "dominant_frequency", "operating_deflection_shape", "contact_sheet",
    "screenshot_html", "find_chromium", "COLOR_MODES", "AMPLIFY_MODES",
]
