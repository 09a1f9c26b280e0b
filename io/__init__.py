"""assetio: the articulated-object model and its file formats (torch-free).

The folder is ``io/`` in the repository and installs as ``assetio``: a
top-level package named ``io`` would shadow Python's standard library.
"""

from .collision import CollisionConfig, CollisionError, decompose, with_collision
from .errors import AssetError, FormatError, ModelError, PoseError
from .kinematics import articulate, forward_kinematics, joint_axes, link_meshes
from .model import DEFAULT_DENSITY, ArticulatedObject, Inertial, Joint, JointType, Link
from .placement import Placed, place, scale_object
from .transforms import Pose

__all__ = [
    "DEFAULT_DENSITY",
    "ArticulatedObject",
    "AssetError",
    "CollisionConfig",
    "CollisionError",
    "FormatError",
    "Inertial",
    "Joint",
    "JointType",
    "Link",
    "ModelError",
    "Placed",
    "Pose",
    "PoseError",
    "articulate",
    "decompose",
    "forward_kinematics",
    "joint_axes",
    "link_meshes",
    "place",
    "read_urdf",
    "scale_object",
    "with_collision",
    "write_mjcf",
    "write_urdf",
    "write_usd",
]


def __getattr__(name):
    # Format writers import their heavy dependencies (pxr, lxml) only when used.
    if name == "write_usd":
        from .usd import write_usd

        return write_usd
    if name in ("read_urdf", "write_urdf"):
        from . import urdf

        return getattr(urdf, name)
    if name == "write_mjcf":
        from .mjcf import write_mjcf

        return write_mjcf
    raise AttributeError(f"module 'assetio' has no attribute {name!r}")
