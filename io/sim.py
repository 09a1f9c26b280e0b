"""Prove exported files in real simulators: Newton for USD, MuJoCo for MJCF and URDF.

These are the checks behind ``scenekit validate`` and the format tests: load
the file, compare forward kinematics with the authored poses, drive joints to
targets with position gains and see where they settle. Newton and MuJoCo are
optional (``pip install 'scenekit[sim]'``) and imported on first use.

Newton runs on the CPU through MuJoCo's C solver
(``SolverMuJoCo(use_mujoco_cpu=True)``); its kernels compile on first use and
are cached in ``WARP_CACHE_PATH`` (set it to a persistent folder).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import AssetError

__all__ = ["DriveResult", "NewtonStage", "drive_mujoco", "load_newton"]


def _require(module: str):
    try:
        return __import__(module)
    except ImportError as e:
        raise AssetError(
            f"{module} is needed to simulate (pip install 'scenekit[sim]'): {e}"
        ) from e


@dataclass
class DriveResult:
    """Where joints settled after a driven simulation.

    Attributes:
        q: joint name or prim path -> final position (rad or m).
        finite: no NaN or inf appeared in any body pose.
        body_drift: body prim path (Newton) or name (MuJoCo) -> how far it
            moved from its start, metres.
        seconds: simulated time.
    """

    q: dict[str, float]
    finite: bool
    body_drift: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0


@dataclass
class NewtonStage:
    """A USD stage loaded into Newton on the CPU.

    Attributes:
        builder: the ``newton.ModelBuilder`` (gains may still be changed before ``finalize``).
        joints: joint prim path -> Newton joint index.
        bodies: body prim path -> Newton body index.
    """

    builder: object
    joints: dict[str, int]
    bodies: dict[str, int]
    path: Path

    def finalize(self):
        return self.builder.finalize(device="cpu")


def load_newton(usd_path: str | os.PathLike) -> NewtonStage:
    """Parse a stage with ``newton.ModelBuilder.add_usd`` (Z up, as our stages are).

    The Newton and PhysX schema resolvers are passed so that authored
    ``PhysicsJointStateAPI`` positions become the builder's initial ``joint_q``
    and ``newton:friction`` / ``newton:armature`` the joints'; the MuJoCo
    solver's attributes are registered so that ``mjc:solimpfriction`` is read.
    """
    os.environ.setdefault("WARP_CACHE_PATH", str(Path.home() / ".cache" / "scenekit-warp"))
    warp = _require("warp")
    warp.config.quiet = True
    warp.config.log_level = warp.LOG_WARNING
    newton = _require("newton")
    builder = newton.ModelBuilder()
    # the solver's own attributes (mjc:solimpfriction, ...) are read only once registered
    newton.solvers.SolverMuJoCo.register_custom_attributes(builder)
    result = builder.add_usd(
        str(usd_path),
        schema_resolvers=[newton.usd.SchemaResolverNewton(), newton.usd.SchemaResolverPhysx()],
    )
    return NewtonStage(
        builder=builder,
        joints=dict(result["path_joint_map"]),
        bodies=dict(result["path_body_map"]),
        path=Path(usd_path),
    )


def newton_body_poses(stage: NewtonStage, model=None) -> dict[str, np.ndarray]:
    """Forward kinematics at the stage's joint state: body path -> (4, 4) world pose."""
    newton = _require("newton")
    from scipy.spatial.transform import Rotation

    model = model or stage.finalize()
    state = model.state()
    newton.eval_fk(model, model.joint_q, model.joint_qd, state)
    bq = state.body_q.numpy()  # rows [px, py, pz, qx, qy, qz, qw]
    out = {}
    for path, b in stage.bodies.items():
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(bq[b, 3:]).as_matrix()
        T[:3, 3] = bq[b, :3]
        out[path] = T
    return out


def drive_newton(
    usd_path: str | os.PathLike,
    targets: Mapping[str, float],
    gains: Mapping[str, tuple[float, float]] | None = None,
    seconds: float = 2.0,
    dt: float = 0.002,
    *,
    drives: bool = True,
) -> DriveResult:
    """Simulate a stage with position drives on ``targets`` (joint prim path -> rad or m).

    ``gains`` gives (stiffness, damping) per driven joint in SI units
    (N m/rad, N m s/rad; N/m, N s/m); a joint it does not name keeps the
    stage's own drive (the authored gains, target 0 unless in ``targets``).
    ``drives=False`` turns every drive off (no stiffness, no damping; joint
    friction and armature stay): what gravity alone does.
    """
    newton = _require("newton")
    stage = load_newton(usd_path)
    b = stage.builder
    for path in targets:
        if path not in stage.joints:
            raise AssetError(f"{usd_path}: no joint at {path!r} (have {sorted(stage.joints)})")
    position = int(newton.JointTargetMode.POSITION)
    for path, (ke, kd) in (gains or {}).items():
        dof = b.joint_qd_start[stage.joints[path]]
        b.joint_target_ke[dof] = ke
        b.joint_target_kd[dof] = kd
        b.joint_target_mode[dof] = position
    if not drives:
        for dof in range(len(b.joint_target_ke)):
            b.joint_target_ke[dof] = b.joint_target_kd[dof] = 0.0
            b.joint_target_mode[dof] = int(newton.JointTargetMode.NONE)
    model = stage.finalize()
    # gains and modes must be final before the solver is made: it builds actuators from them
    solver = newton.solvers.SolverMuJoCo(model, use_mujoco_cpu=True)
    control = model.control()
    q_start = model.joint_q_start.numpy()
    target_q = control.joint_target_q.numpy()
    for path, value in targets.items():
        target_q[q_start[stage.joints[path]]] = value
    control.joint_target_q.assign(target_q)

    s0, s1 = model.state(), model.state()
    newton.eval_fk(model, model.joint_q, model.joint_qd, s0)
    start = s0.body_q.numpy().copy()
    for _ in range(round(seconds / dt)):
        s0.clear_forces()
        solver.step(s0, s1, control, None, dt)
        s0, s1 = s1, s0
    body_q = s0.body_q.numpy()
    finite = bool(np.all(np.isfinite(body_q)))
    q = s0.joint_q.numpy()
    moving = {p: j for p, j in stage.joints.items() if q_start[j + 1] > q_start[j]}
    return DriveResult(
        q={path: float(q[q_start[j]]) for path, j in moving.items()},
        finite=finite,
        body_drift={
            path: float(np.linalg.norm(body_q[i, :3] - start[i, :3]))
            for path, i in stage.bodies.items()
        },
        seconds=seconds,
    )


def drive_mujoco(
    path: str | os.PathLike,
    targets: Mapping[str, float],
    gains: Mapping[str, tuple[float, float]] | None = None,
    seconds: float = 2.0,
    *,
    drives: bool = True,
) -> DriveResult:
    """Load an MJCF or URDF in MuJoCo and drive ``targets`` (joint name -> rad or m).

    A joint with a position actuator of its own (``drive_<joint>``, as
    :func:`assetio.mjcf.write_mjcf` writes) is driven by it at its gains (the
    joint's damping as the drive's); ``gains`` (joint name -> (kp, kv), SI)
    replace them, or add an actuator where there is none (a URDF).
    ``drives=False`` zeroes every actuator and every joint's damping (joint
    friction and armature stay): what gravity alone does.
    """
    mujoco = _require("mujoco")
    spec = mujoco.MjSpec.from_file(str(path))
    own = {a.target: a for a in spec.actuators if a.trntype == mujoco.mjtTrn.mjTRN_JOINT}
    for name in targets:
        if name not in own and (gains is None or name not in gains):
            raise AssetError(f"{path}: joint {name!r} has no actuator and no gains were given")
    for name, (kp, kv) in (gains or {}).items():
        act = own.get(name) or spec.add_actuator(
            name=f"drive_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.gainprm = [kp] + [0.0] * 9
        act.biasprm = [0.0, -kp, -kv] + [0.0] * 7
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        own[name] = act
    model = spec.compile()
    if not drives:
        model.actuator_gainprm[:] = 0.0
        model.actuator_biasprm[:] = 0.0
        model.dof_damping[:] = 0.0
    data = mujoco.MjData(model)
    for name, value in targets.items():
        data.ctrl[model.actuator(own[name].name).id] = value
    mujoco.mj_forward(model, data)
    start = data.xpos.copy()
    for _ in range(math.ceil(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    finite = bool(np.all(np.isfinite(data.xpos)) and np.all(np.isfinite(data.qpos)))
    q = {}
    for j in range(model.njnt):
        joint = model.joint(j)
        if joint.name:
            q[joint.name] = float(data.qpos[model.jnt_qposadr[j]])
    drift = {
        model.body(i).name: float(np.linalg.norm(data.xpos[i] - start[i]))
        for i in range(model.nbody)
    }
    return DriveResult(q=q, finite=finite, body_drift=drift, seconds=seconds)
