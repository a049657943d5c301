"""High-order central differences for the derivative tests (reference, not code under test)."""
from __future__ import annotations

C8 = (4 / 5, -1 / 5, 4 / 105, -1 / 280)   # 8th-order central difference weights


def d8(f, x0, e, h):
    """∂f/∂x along the unit vector e at x0, 8th-order central differences with step h
    (truncation O(h⁸), round-off ≈ machine epsilon · |f| / h)."""
    return sum(c * (f(x0 + k * h * e) - f(x0 - k * h * e)) for k, c in enumerate(C8, 1)) / h
