"""``scenekit render out/``: each object of a build at several states, as a PNG strip.

    scenekit render out/ [--object ID] [--states 6]   # -> out/previews/<id>.png

The images come from :mod:`assetio.render` (ray casting, headless; see there
for the camera and the states).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from assetio import ArticulatedObject, read_urdf
from assetio.render import object_states, part_colors, render_object_strip

__all__ = ["object_states", "part_colors", "preview_sheet", "render_build", "render_object_strip"]


def preview_sheet(obj: ArticulatedObject, title: str, states: int = 6, size: int = 240):
    """A PIL image: ``obj`` at ``states`` states side by side, under a line naming its joints."""
    from PIL import Image, ImageDraw

    strip, _ = render_object_strip(obj, states, size)
    sheet = Image.new("RGB", (strip.shape[1], strip.shape[0] + 20), "white")
    sheet.paste(Image.fromarray(strip), (0, 20))
    moving = ", ".join(f"{j.name} ({j.type})" for j in obj.movable_joints) or "rigid"
    ImageDraw.Draw(sheet).text((4, 4), f"{title}: {moving}", fill=(0, 0, 0))
    return sheet


def render_build(
    out: str | os.PathLike, object_id: str | None = None, states: int = 6, size: int = 240
) -> list[Path]:
    """Write ``out/previews/<id>.png`` per object of a build (or one); link them in the report."""
    out = Path(out)
    report_path = out / "report.json"
    report = json.loads(report_path.read_text())
    ids = [o["id"] for o in report["objects"]]
    if object_id is not None and object_id not in ids:
        raise KeyError(f"{out}: no object {object_id!r} (have {', '.join(ids)})")
    written = []
    (out / "previews").mkdir(exist_ok=True)
    for entry in report["objects"]:
        if object_id is not None and entry["id"] != object_id:
            continue
        urdf = out / "objects" / entry["id"] / "urdf" / f"{entry['id']}.urdf"
        path = out / "previews" / f"{entry['id']}.png"
        preview_sheet(read_urdf(urdf), entry["id"], states, size).save(path)
        entry["preview"] = str(path.relative_to(out))
        written.append(path)
    files = report.setdefault("files", [])  # the build's own files, which a rebuild replaces
    files.extend(sorted({str(p.relative_to(out)) for p in written} - set(files)))
    tmp = report_path.with_name(".report.json.tmp")
    tmp.write_text(json.dumps(report, indent=2) + "\n")
    os.replace(tmp, report_path)
    return written
