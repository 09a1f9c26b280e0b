"""Compose docs/images/kitchen.png from a build of the kitchen example.

    scenekit build examples/kitchen/scene.json -o out/kitchen --previews
    python docs/images/compose_kitchen.py out/kitchen docs/images/kitchen.png

The input image on the left; beside it, six objects as scenekit rebuilt
them, each at rest, half open and fully open (panels 1, 4 and 6 of
``scenekit render``'s six states).
"""

from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image

OBJECTS = ("fridge", "microwave", "dishwasher", "laptop", "oven", "cabinet")
STATES = (0, 3, 5)
PANELS = 6
HEADER = 20  # the title strip of a preview


def compose(build: Path, image: Path, out: Path) -> None:
    crops = []
    for name in OBJECTS:
        strip = Image.open(build / "previews" / f"{name}.png").convert("RGB")
        w = strip.width // PANELS
        crops.append([strip.crop((k * w, HEADER, (k + 1) * w, strip.height)) for k in STATES])
    cw, ch = crops[0][0].size
    photo = Image.open(image).convert("RGB")
    photo = photo.resize((photo.width * 2 * ch // photo.height, 2 * ch))
    rows = (len(OBJECTS) + 1) // 2
    sheet = Image.new("RGB", (photo.width + 2 * len(STATES) * cw, rows * ch), "white")
    sheet.paste(photo, (0, (sheet.height - photo.height) // 2))
    for i, row in enumerate(crops):
        x0 = photo.width + (i % 2) * len(STATES) * cw
        for k, panel in enumerate(row):
            sheet.paste(panel, (x0 + k * cw, (i // 2) * ch))
    sheet.save(out)


if __name__ == "__main__":
    build = Path(sys.argv[1] if len(sys.argv) > 1 else "out/kitchen")
    out = Path(sys.argv[2] if len(sys.argv) > 2 else "docs/images/kitchen.png")
    compose(build, Path("examples/kitchen/image.png"), out)
