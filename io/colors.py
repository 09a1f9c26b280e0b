"""Display colours of links: the link's own, else one per semantic label."""

from __future__ import annotations

from .model import Link

__all__ = ["LABEL_COLORS", "link_color"]

LABEL_COLORS = {
    "body": (0.72, 0.66, 0.58),
    "base": (0.72, 0.66, 0.58),
    "door": (0.35, 0.55, 0.80),
    "drawer": (0.85, 0.55, 0.30),
    "lid": (0.45, 0.75, 0.45),
    "handle": (0.25, 0.25, 0.25),
    "knob": (0.80, 0.25, 0.25),
    "button": (0.80, 0.25, 0.25),
}
PALETTE = [(0.55, 0.45, 0.75), (0.30, 0.70, 0.70), (0.85, 0.75, 0.30), (0.70, 0.40, 0.55)]


def link_color(link: Link, index: int = 0) -> tuple[float, float, float]:
    """RGB in [0, 1]: ``link.color``, else its label's colour, else a palette entry."""
    if link.color is not None:
        return link.color
    if link.label in LABEL_COLORS:
        return LABEL_COLORS[link.label]
    return PALETTE[index % len(PALETTE)]
