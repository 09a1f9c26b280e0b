"""Importers of upstream scene reconstructors' outputs (see :mod:`assetio.importers`).

from scenekit.importers import save_sam3d
save_sam3d(inference(image, mask), "sam3d_out", "chair", category="Chair", image=image)
# then: scenekit import sam3d sam3d_out -o scene/scene.json
"""

from assetio.importers import import_midi, import_sam3d, save_sam3d

__all__ = ["import_midi", "import_sam3d", "save_sam3d"]
