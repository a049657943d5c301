"""Signal helpers of the run post-processing: moving mean/max, the envelope of an
oscillation about its slowly varying mean, the dominant frequency."""
from __future__ import annotations

import numpy as np


def moving_mean(x, n: int):
    """Centred moving average over n samples (edges: shrinking window)."""
    x = np.asarray(x, float)
    n = max(1, int(n))
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(len(x))
    lo = np.clip(i - n // 2, 0, len(x))
    hi = np.clip(i + n - n // 2, 0, len(x))
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


def moving_max(x, n: int):
    from scipy.ndimage import maximum_filter1d

    return maximum_filter1d(np.asarray(x, float), size=max(1, int(n)), mode="nearest")


def envelope(t, x, window_s: float = 0.2):
    """(mean, amplitude envelope) of a signal: the slowly varying mean as a cubic Savitzky–Golay
    smoothing over `window_s` (follows quasi-static trends with curvature), the envelope as the
    moving max of |x − mean| over the same window."""
    from scipy.signal import savgol_filter

    t = np.asarray(t)
    x = np.asarray(x, float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    n = max(1, int(round(window_s / dt)))
    if n >= 5 and len(x) > n:
        m = savgol_filter(x, n | 1, 3, mode="interp")
    else:
        m = moving_mean(x, n)
    return m, moving_max(np.abs(x - m), n)


def dominant_frequency(t, x, f_lo: float = 2.0, f_hi: float = 200.0) -> float:
    """Frequency (Hz) of the largest spectral peak of the detrended signal in [f_lo, f_hi]."""
    t = np.asarray(t, float)
    if len(t) < 16:
        return float("nan")
    dt = float(np.median(np.diff(t)))
    x = np.asarray(x, float)
    m, _ = envelope(t, x, 0.2)
    y = (x - m) * np.hanning(len(x))
    Y = np.abs(np.fft.rfft(y))
    f = np.fft.rfftfreq(len(y), dt)
    sel = (f >= f_lo) & (f <= min(f_hi, 0.5 / dt))
    if not sel.any() or Y[sel].max() <= 0:
        return float("nan")
    return float(f[sel][np.argmax(Y[sel])])
