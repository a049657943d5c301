"""Reduced models of the magnetic track brake (MODEL §6, thesis §3.2).

* :class:`MinimalModel` — quarter MTB, yaw α about a pivot, one contact point,
  quarter circuit, x-only friction; state (α, α̇, φ) (Papers B, C).
* :class:`BrakeFrameModel` — four corners yawing about their pivots, coupled
  by the influence coefficients δ_ψψ and the shared full circuit; state
  (β, β̇, φ) ∈ R¹² (Paper D).
* :class:`CornerModel` — one corner with front endpiece, condensed
  intermediate elements and rear endpiece, motional eddy MMF, in-plane
  friction; state (α, α̇, φ) (Paper E).

All per-element physics comes from :mod:`mtb_mbs.model.core`; the models
only map the yaw coordinates onto the corner coordinates (q = T β).
"""
from mtb_mbs.reduced.common import MODELS, ModelError, QuarterModel, frame_mode_data
from mtb_mbs.reduced.minimal import MinimalModel
from mtb_mbs.reduced.brake_frame import BrakeFrameModel
from mtb_mbs.reduced.corner import CornerModel

_CLASSES = {"minimal": MinimalModel, "frame": BrakeFrameModel, "corner": CornerModel}


def make_model(name: str, params=None, **options):
    """Build a reduced model by name ("minimal", "frame", "corner").

    ``options`` are passed to the model class (e.g. lateral_friction=False,
    structural_damping=False); unknown names raise :class:`ModelError`.
    """
    if name not in _CLASSES:
        raise ModelError(f"model = {name!r}: unknown reduced model; allowed: {', '.join(MODELS)}")
    cls = _CLASSES[name]
    try:
        return cls(params, **options)
    except TypeError as exc:
        raise ModelError(f"model {name!r}: invalid option ({exc})") from None


__all__ = ["MODELS", "ModelError", "QuarterModel", "MinimalModel", "BrakeFrameModel",
           "CornerModel", "make_model", "frame_mode_data"]
