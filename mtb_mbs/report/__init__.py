"""Output of runs: the results directory and its plots, 3D animations.

* :mod:`~mtb_mbs.report.results` — the results directory of ``mtb-mbs run``
  (timeseries.npz/.csv, params.json, summary.json, PNG plots; atomic writes:
  :func:`write_results`, :func:`summarize`, :func:`atomic_write_bytes`, ...).
* :mod:`~mtb_mbs.report.animation` — headless meshcat HTML animation, contact
  sheet and browser screenshot of a results directory.

``animation`` is a subpackage and is not imported here (it needs meshcat).
"""
from mtb_mbs.report.results import (NPZ_KEYS, atomic_write_bytes, atomic_write_text, envelope,
                                    summarize, write_json, write_plots, write_results)

__all__ = ["NPZ_KEYS", "atomic_write_bytes", "atomic_write_text", "envelope", "summarize",
           "write_json", "write_plots", "write_results"]
