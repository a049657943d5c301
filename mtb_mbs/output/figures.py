"""The footer every figure carries (issue 12: the scenario, every override and the options),
wrapped to the figure's width so that a long override list is never cut off at the right edge."""
from __future__ import annotations

import textwrap

FOOTER_PT = 6.5                 # footer font size (points)


def footer_lines(footer: str, width_in: float) -> list[str]:
    """The footer broken at spaces into lines that fit a figure ``width_in`` inches wide: at most
    width / (0.6 em) characters of the footer font per line (DejaVu Sans' common glyphs are
    ≤ 0.6 em wide; a line of nothing but digits, 0.64 em, does not occur in a footer)."""
    n = max(20, int(width_in * 72.0 / (0.6 * FOOTER_PT)))
    return [ln for para in footer.splitlines() for ln in (textwrap.wrap(para, n, break_on_hyphens=False) or [""])]


def place_footer(fig, footer: str, layout: bool = True):
    """Write the wrapped footer at the bottom left of ``fig``; with ``layout`` the axes are laid out
    (tight_layout) above it. Returns the text artist."""
    lines = footer_lines(footer, fig.get_figwidth())
    text = fig.text(0.005, 0.004, "\n".join(lines), fontsize=FOOTER_PT, color="0.25", ha="left", va="bottom",
                    linespacing=1.15)
    if layout:
        bottom = 0.012 + len(lines) * 1.2 * FOOTER_PT / (72.0 * fig.get_figheight())
        fig.tight_layout(rect=(0, min(0.5, bottom), 1, 1))
    return text
