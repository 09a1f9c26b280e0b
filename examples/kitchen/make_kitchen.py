"""Make ``examples/kitchen/``: a small scene like a single-image reconstructor's output.

    pip install embreex   # trimesh's fast ray caster (its fallback needs tens of GB here)
    python examples/kitchen/make_kitchen.py

Seven procedural objects (``objectrec.data.procedural``) stand in a kitchen:
a refrigerator, a dishwasher, an oven and a cabinet along the back wall, a
microwave on the cabinet, a table in front with a laptop on it. Each is what
SAM 3D Objects or MIDI would hand over: **one fused outer surface** in the
object's canonical frame (centred, longest side 1, +Z up, front -Y; the
observation of ``objectrec.data.observation.observe``, decimated), and a pose
(yaw, translation, the object's real size as a uniform scale). The table is
marked ``articulated: false`` (the rigid object of the scene).

A pinhole camera (640 x 480, f = 560 px) at (0.3, -3.4, 1.7) m looks at
(0, 0.6, 0.6) m. ``image.png`` and ``masks/<id>.png`` are rendered by
:func:`assetio.render.render` (one ray per pixel at the posed meshes): Lambert
shading for the image, first-hit object for the masks.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from assetio.render import PinholeCamera, render
from assetio.transforms import axis_angle, quat_wxyz
from objectrec.data import procedural
from objectrec.data.observation import ObservationConfig, observe

HERE = Path(__file__).resolve().parent

# id, category, seed, yaw (rad), where the bottom centre stands (x, y), on top of (id or None)
LAYOUT = [
    ("fridge", "Refrigerator", 11, 0.0, (-1.35, 1.0), None),
    ("dishwasher", "Dishwasher", 4, 0.0, (-0.55, 1.0), None),
    ("oven", "Oven", 2, 0.0, (0.1, 1.0), None),
    ("cabinet", "StorageFurniture", 3, 0.0, (0.85, 1.0), None),
    ("microwave", "Microwave", 5, 0.0, (0.85, 0.95), "cabinet"),
    ("table", "Table", 8, 0.25, (0.0, -0.6), None),
    ("laptop", "Laptop", 6, -0.3, (0.05, -0.6), "table"),
]
RIGID = {"table"}
WIDTH, HEIGHT, FOCAL = 640, 480, 560.0
EYE, TARGET = np.array([0.3, -3.4, 1.7]), np.array([0.0, 0.6, 0.6])
FACES = 6000
PALETTE = [
    (0.85, 0.86, 0.88), (0.75, 0.78, 0.80), (0.30, 0.30, 0.32), (0.72, 0.55, 0.38),
    (0.20, 0.20, 0.22), (0.62, 0.45, 0.30), (0.55, 0.57, 0.60),
]  # fmt: skip


def _objects():
    observation = ObservationConfig(resolution=80, decimate=FACES)
    placed, tops = [], {}
    for oid, category, seed, yaw, (x, y), on in LAYOUT:
        obj = procedural.generate(category, seed=seed)
        mesh = observe(obj, observation, seed=seed).mesh
        scale = float(obj.metadata["scale_m"])
        R = axis_angle([0.0, 0.0, 1.0], yaw)
        z = tops.get(on, 0.0) - scale * mesh.bounds[0, 2]  # stand on the floor or the support
        t = np.array([x, y, z])
        world = (scale * mesh.vertices) @ R.T + t
        tops[oid] = world[:, 2].max()
        placed.append((oid, category, obj, mesh, R, t, scale, world))
    return placed


def _render(placed):
    camera = PinholeCamera(tuple(EYE), tuple(TARGET), WIDTH, HEIGHT, FOCAL)
    meshes = [
        trimesh.Trimesh(world, mesh.faces, process=False) for *_, mesh, _, _, _, world in placed
    ]
    image, ids = render(meshes, PALETTE[: len(meshes)], camera)
    image[ids < 0] = (237, 232, 219)  # wall and floor
    return image, ids


def main() -> None:
    placed = _objects()
    (HERE / "meshes").mkdir(exist_ok=True)
    (HERE / "masks").mkdir(exist_ok=True)
    image, ids = _render(placed)
    Image.fromarray(image).save(HERE / "image.png", optimize=True)
    objects = []
    for k, (oid, category, obj, mesh, R, t, scale, _) in enumerate(placed):
        mesh.export(HERE / "meshes" / f"{oid}.ply")
        Image.fromarray(((ids == k) * 255).astype(np.uint8)).save(
            HERE / "masks" / f"{oid}.png", optimize=True
        )
        objects.append(
            {
                "id": oid,
                "mesh": f"meshes/{oid}.ply",
                "mask": f"masks/{oid}.png",
                "pose": {
                    "rotation": quat_wxyz(R).round(9).tolist(),
                    "translation": t.round(6).tolist(),
                    "scale": round(scale, 6),
                },
                "category": category,
                "articulated": oid not in RIGID,
            }
        )
        print(
            f"{oid:<11} {category:<17} {obj.metadata['variant']:<16} {len(mesh.faces):>6} faces, "
            f"{sum(j.type != 'fixed' for j in obj.joints)} moving parts, {(ids == k).sum():>6} px"
        )
    scene = {
        "name": "kitchen",
        "image": "image.png",
        "camera": {
            "fx": FOCAL,
            "fy": FOCAL,
            "cx": WIDTH / 2,
            "cy": HEIGHT / 2,
            "width": WIDTH,
            "height": HEIGHT,
        },
        "objects": objects,
    }
    (HERE / "scene.json").write_text(json.dumps(scene, indent=2) + "\n")


if __name__ == "__main__":
    main()
