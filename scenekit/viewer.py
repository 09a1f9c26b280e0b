"""``scenekit view out/``: the built scene in a browser, a slider per joint (viser).

The page shows every object at its pose, its parts coloured (grey base, a
colour per moving part), each joint's axis as a line through its pivot, and in
the side panel, per object, a slider per movable joint across its limits (a
continuous joint: one full turn) and the report's status and warnings. Two
toggles show the collision pieces and the original static input mesh.

The server binds ``127.0.0.1`` unless told otherwise, on exactly the port
asked for (a port in use is an error, not a move to the next one). It reads
only files inside the build folder: an object id from ``report.json`` that
would lead outside it is refused, and the static input mesh is the object's
parts at rest (which partition the input mesh) rather than the file the
report names. :class:`SceneViewer` is also the Python API:
``set_joint(object_id, joint, q)`` moves a part as its slider would.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import trimesh

from assetio import ArticulatedObject, JointType, forward_kinematics, link_meshes, read_urdf
from assetio.kinematics import joint_axes
from assetio.render import part_colors
from assetio.transforms import quat_wxyz, rotation_from_quat

__all__ = ["SceneViewer"]


def _rgb(color) -> tuple[int, int, int]:
    return tuple(round(255 * c) for c in color)


class SceneViewer:
    """A viser server showing the build in ``out`` (see the module doc)."""

    def __init__(self, out: str | os.PathLike, host: str = "127.0.0.1", port: int = 8080):
        import viser

        self.out = Path(out)
        self.report = json.loads((self.out / "report.json").read_text())
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        if self.port != port:  # viser moves on to the next free port by itself
            self.server.stop()
            raise OSError(f"port {port} on {host} is in use (pick another with --port)")
        self.server.scene.set_up_direction("+z")
        self.objects: dict[str, ArticulatedObject] = {}
        self.poses: dict[str, np.ndarray] = {}
        self.q: dict[str, dict[str, float]] = {}
        self.sliders: dict[tuple[str, str], object] = {}
        self._links: dict[str, dict[str, object]] = {}
        self._collision: list = []
        self._axes: dict[str, object] = {}
        self._sources: list = []
        lows, highs = [], []
        for entry in self.report["objects"]:
            self._add_object(entry, lows, highs)
        self._add_gui()
        if lows:
            lo, hi = np.min(lows, axis=0), np.max(highs, axis=0)
            centre = (lo + hi) / 2
            reach = float(np.linalg.norm(hi - lo))
            self.server.initial_camera.look_at = tuple(centre)
            self.server.initial_camera.position = tuple(centre + reach * np.array([0.3, -0.9, 0.5]))
        self.server.scene.add_grid("/ground", width=20, height=20, plane="xy", cell_size=0.5)

    # -- the scene ---------------------------------------------------------------------------

    def _inside(self, *parts: str) -> Path:
        """``out/parts...``, refused (ValueError) if it would lead outside the build folder."""
        path = self.out.joinpath(*parts)
        if any(p in ("", ".", "..") or "/" in p or "\\" in p for p in parts) or not (
            path.resolve().is_relative_to(self.out.resolve())
        ):
            raise ValueError(f"{self.out / 'report.json'}: {'/'.join(parts)!r} leaves the build")
        return path

    def _add_object(self, entry: dict, lows: list, highs: list) -> None:
        oid = entry["id"]
        obj = read_urdf(self._inside("objects", oid, "urdf", f"{oid}.urdf"))
        T = np.eye(4)
        T[:3, :3] = rotation_from_quat(entry["pose"]["rotation"])
        T[:3, 3] = entry["pose"]["translation"]
        self.objects[oid], self.poses[oid] = obj, T
        self.q[oid] = {j.name: 0.0 for j in obj.movable_joints}
        colors = part_colors(obj)
        handles = {}
        for link in obj.links:
            if link.mesh is None:
                continue
            handles[link.name] = self.server.scene.add_mesh_simple(
                f"/objects/{oid}/{link.name}",
                np.asarray(link.mesh.vertices, dtype=np.float32),
                np.asarray(link.mesh.faces, dtype=np.uint32),
                color=_rgb(colors[link.name]),
                flat_shading=False,
            )
            # children of the link's node: viser moves them with it (they are in the link frame)
            for k, piece in enumerate(link.collision or ()):
                self._collision.append(
                    self.server.scene.add_mesh_simple(
                        f"/objects/{oid}/{link.name}/collision_{k}",
                        np.asarray(piece.vertices, dtype=np.float32),
                        np.asarray(piece.faces, dtype=np.uint32),
                        color=(40, 200, 120),
                        wireframe=True,
                        visible=False,
                    )
                )
            world = link.mesh.vertices @ T[:3, :3].T + T[:3, 3]
            lows.append(world.min(0))
            highs.append(world.max(0))
        self._links[oid] = handles
        rest = link_meshes(obj)  # the parts at rest: the input mesh, scale baked
        if rest:
            mesh = trimesh.util.concatenate(list(rest.values()))
            self._sources.append(
                self.server.scene.add_mesh_simple(
                    f"/sources/{oid}",
                    np.asarray(mesh.vertices, dtype=np.float32),
                    np.asarray(mesh.faces, dtype=np.uint32),
                    color=(200, 200, 200),
                    opacity=0.5,
                    position=tuple(T[:3, 3]),
                    wxyz=tuple(quat_wxyz(T[:3, :3])),
                    visible=False,
                )
            )
        self._update(oid)

    def _update(self, oid: str) -> None:
        obj, T = self.objects[oid], self.poses[oid]
        poses = forward_kinematics(obj, self.q[oid])
        for name, handle in self._links[oid].items():
            W = T @ poses[name]
            handle.position = tuple(W[:3, 3])
            handle.wxyz = tuple(quat_wxyz(W[:3, :3]))
        for name, (pivot, axis) in joint_axes(obj, self.q[oid]).items():
            p = T[:3, :3] @ pivot + T[:3, 3]
            a = T[:3, :3] @ axis
            length = 0.15
            points = np.array([[p - length * a, p + length * a]], dtype=np.float32)
            key = f"{oid}/{name}"
            if key in self._axes:
                self._axes[key].points = points
            else:
                self._axes[key] = self.server.scene.add_line_segments(
                    f"/axes/{key}", points, colors=(255, 200, 0), thickness=0.01
                )

    # -- the side panel ----------------------------------------------------------------------

    def _add_gui(self) -> None:
        gui = self.server.gui
        collision = gui.add_checkbox("collision shapes", False)
        source = gui.add_checkbox("static input mesh", False)

        @collision.on_update
        def _(_event) -> None:
            for h in self._collision:
                h.visible = collision.value

        @source.on_update
        def _(_event) -> None:
            for h in self._sources:
                h.visible = source.value

        for entry in self.report["objects"]:
            oid = entry["id"]
            with gui.add_folder(f"{oid} ({entry['status']})"):
                notes = ([entry["error"]] if entry.get("error") else []) + entry.get("warnings", [])
                if notes:
                    gui.add_markdown("\n".join(f"- {n}" for n in notes))
                for joint in self.objects[oid].movable_joints:
                    if joint.type is JointType.CONTINUOUS:
                        lo, hi = -np.pi, np.pi
                    else:
                        lo, hi = joint.limits
                    step = (hi - lo) / 200 if hi > lo else 0.01
                    slider = gui.add_slider(f"{joint.name} ({joint.type})", lo, hi, step, 0.0)
                    slider.on_update(self._on_slider(oid, joint.name))
                    self.sliders[(oid, joint.name)] = slider

    def _on_slider(self, oid: str, joint: str):
        def update(_event) -> None:
            self.q[oid][joint] = float(self.sliders[(oid, joint)].value)
            self._update(oid)

        return update

    # -- the Python API ----------------------------------------------------------------------

    def set_joint(self, object_id: str, joint: str, q: float) -> None:
        """Move ``joint`` of ``object_id`` to ``q`` (clamped to its slider), as the page would."""
        slider = self.sliders[(object_id, joint)]
        slider.value = float(np.clip(q, slider.min, slider.max))
        self.q[object_id][joint] = float(slider.value)
        self._update(object_id)

    def close(self) -> None:
        self.server.stop()
