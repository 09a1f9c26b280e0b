"""Physics rules (assetio.physics, masses in assetio.model): shells, the mass cap, joint
dynamics from the parts, the same figures in USD, MJCF and URDF, and what MuJoCo does
with them: a 2 g button and a 30 kg door reach their targets alike, nothing sags."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh

from assetio import ArticulatedObject, Joint, Link, examples, place, read_urdf, write_urdf
from assetio.model import MASS_RATIO_CAP, Inertial, ModelError, shell_inertial
from assetio.physics import (
    ARMATURE_FRACTION,
    DEADBAND,
    FREQUENCY_HZ,
    FRICTION_MARGIN,
    GRAVITY,
    MAX_FREQUENCY_HZ,
    joint_dynamics,
)
from assetio.transforms import make_transform


def _box(extents, centre=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=make_transform(translation=centre))


# -- masses ---------------------------------------------------------------------------------------


def test_a_hollow_carcass_weighs_its_panels():
    """A closed 1 x 0.6 x 2 m box (a fridge's outer surface): 7.6 m^2 of 18 mm panel
    at 500 kg/m^3 is 68.4 kg, not the 600 kg block."""
    link = Link("body", _box((1.0, 0.6, 2.0)), density=500.0)
    assert link.mass_properties.mass == pytest.approx(7.6 * 0.018 * 500.0)
    solid = Link("body", _box((1.0, 0.6, 2.0)), density=500.0, wall_thickness=None)
    assert solid.mass_properties.mass == pytest.approx(600.0)


def test_small_and_thin_parts_stay_solid():
    knob = Link("knob", _box((0.04, 0.04, 0.03)), density=500.0)
    assert knob.mass_properties.mass == pytest.approx(0.04 * 0.04 * 0.03 * 500.0)
    panel = Link("door", _box((0.6, 0.02, 0.8)), density=500.0)  # thinner than two walls
    assert panel.mass_properties.mass == pytest.approx(0.6 * 0.02 * 0.8 * 500.0)


def test_shell_inertia_of_a_cube_is_five_eighteenths():
    """A thin cubic shell of side a: I = 5/18 m a^2 about every axis, centred."""
    props = shell_inertial(_box((2.0, 2.0, 2.0), centre=(1.0, 2.0, 3.0)), 100.0, 0.01)
    assert props.mass == pytest.approx(24.0 * 0.01 * 100.0)
    assert np.allclose(props.com, [1.0, 2.0, 3.0])
    assert np.allclose(props.inertia, np.eye(3) * 5.0 / 18.0 * props.mass * 4.0)


def test_a_bad_wall_thickness_is_named():
    with pytest.raises(ModelError, match=r"link 'a'.wall_thickness: must be a finite number > 0"):
        Link("a", _box((1, 1, 1)), wall_thickness=0.0)


def _fridge_with_button() -> ArticulatedObject:
    body = Link("body", inertial=Inertial(50.0, inertia=np.eye(3) * 5.0))
    button = Link("button", inertial=Inertial(0.002, inertia=np.eye(3) * 1e-8))
    push = Joint("push", "prismatic", "body", "button", axis=(0, 1, 0), limits=(0.0, 0.004))
    return ArticulatedObject("fridge", (body, button), (push,))


def test_light_links_are_raised_to_the_mass_ratio_cap():
    obj = _fridge_with_button()
    raised = obj.inertials["button"]
    assert raised.mass == pytest.approx(50.0 / MASS_RATIO_CAP)
    assert np.allclose(raised.inertia, np.eye(3) * 1e-8 * raised.mass / 0.002)  # same shape
    assert obj.inertials["body"] is obj.link("body").mass_properties
    assert obj.mass == pytest.approx(50.0 + 50.0 / MASS_RATIO_CAP)


# -- joint dynamics -------------------------------------------------------------------------------


def _hinged(mass, size, axis, lever, limits=(0.0, math.pi / 2)) -> ArticulatedObject:
    """A base and a part of ``mass`` whose centre is ``lever`` from a hinge along ``axis``."""
    part = Inertial(mass, com=lever, inertia=np.eye(3) * mass * size**2 / 6.0)
    base = Link("base", inertial=Inertial(max(mass, 1.0), inertia=np.eye(3)))
    hinge = Joint("hinge", "revolute", "base", "part", axis=axis, limits=limits)
    return ArticulatedObject("o", (base, Link("part", inertial=part)), (hinge,))


def test_revolute_inertia_is_about_the_axis_through_the_pivot():
    obj = _hinged(30.0, 0.8, (0, 0, 1), (0.4, 0.0, 0.0))
    dyn = joint_dynamics(obj)["hinge"]
    assert dyn.inertia == pytest.approx(30.0 * 0.8**2 / 6.0 + 30.0 * 0.4**2)
    assert dyn.armature == pytest.approx(ARMATURE_FRACTION * dyn.inertia)


def test_prismatic_inertia_is_the_moving_mass():
    cab = examples.cabinet()
    dyn = joint_dynamics(cab)["drawer_0_slide"]
    assert dyn.inertia == pytest.approx(cab.inertials["drawer_0"].mass)


def test_a_vertical_hinge_needs_no_friction_and_drives_at_the_stated_frequency():
    total = joint_dynamics(_hinged(30.0, 0.8, (0, 0, 1), (0.4, 0.0, 0.0)))["hinge"]
    assert total.gravity_load == pytest.approx(0.0, abs=1e-9) and total.friction == 0.0
    assert total.frequency == pytest.approx(FREQUENCY_HZ)
    inertia = total.inertia + total.armature
    assert total.damping == pytest.approx(2.0 * math.sqrt(total.stiffness * inertia))  # zeta 1


def test_a_horizontal_hinge_holds_its_weight_within_the_deadband():
    """A lid 0.2 m from a horizontal hinge: friction 1.5 m g r; the drive stiff
    enough that friction leaves at most DEADBAND of error."""
    dyn = joint_dynamics(_hinged(1.0, 0.3, (1, 0, 0), (0.0, 0.2, 0.0)))["hinge"]
    assert dyn.gravity_load == pytest.approx(1.0 * GRAVITY * 0.2)
    assert dyn.friction == pytest.approx(FRICTION_MARGIN * dyn.gravity_load)
    assert dyn.friction / dyn.stiffness <= DEADBAND[0] * (1 + 1e-9)
    assert FREQUENCY_HZ < dyn.frequency <= MAX_FREQUENCY_HZ * (1 + 1e-9)


def test_gravity_load_is_the_largest_over_the_range():
    """An oven door hinged at its foot, upright at rest: no torque at q = 0, the
    door's full weight at arm's length once it lies flat at 90 degrees."""
    obj = _hinged(8.0, 0.6, (1, 0, 0), (0.0, 0.0, 0.3))
    assert joint_dynamics(obj)["hinge"].gravity_load == pytest.approx(8.0 * GRAVITY * 0.3)
    short = _hinged(8.0, 0.6, (1, 0, 0), (0.0, 0.0, 0.3), limits=(0.0, math.pi / 6))
    assert joint_dynamics(short)["hinge"].gravity_load == pytest.approx(
        8.0 * GRAVITY * 0.3 * math.sin(math.pi / 6)
    )


def test_gravity_follows_the_placement():
    """The same lid turned on its side: its hinge is vertical, nothing to hold."""
    obj = _hinged(1.0, 0.3, (1, 0, 0), (0.0, 0.2, 0.0))
    on_side = joint_dynamics(obj, gravity=np.array([-GRAVITY, 0.0, 0.0]))["hinge"]
    assert on_side.friction == pytest.approx(0.0, abs=1e-9)


# -- the same figures in every format -------------------------------------------------------------


def test_urdf_mjcf_and_usd_carry_the_same_damping_friction_and_armature(tmp_path):
    from pxr import Usd, UsdPhysics

    from assetio import write_mjcf, write_usd

    laptop = examples.laptop()
    dyn = joint_dynamics(laptop)["lid_hinge"]
    urdf = ET.parse(write_urdf(laptop, tmp_path / "u" / "laptop.urdf")).getroot()
    el = urdf.find("joint[@name='lid_hinge']/dynamics")
    assert float(el.get("damping")) == pytest.approx(dyn.damping)
    assert float(el.get("friction")) == pytest.approx(dyn.friction)
    mjcf = ET.parse(write_mjcf(laptop, tmp_path / "m" / "laptop.xml")).getroot()
    joint = mjcf.find(".//joint[@name='lid_hinge']")
    for attr, value in [("damping", dyn.damping), ("frictionloss", dyn.friction),
                        ("armature", dyn.armature)]:  # fmt: skip
        assert float(joint.get(attr)) == pytest.approx(value), attr
    actuator = mjcf.find("actuator/position[@joint='lid_hinge']")
    assert float(actuator.get("kp")) == pytest.approx(dyn.stiffness)
    stage = Usd.Stage.Open(str(write_usd(laptop, tmp_path / "s.usda")))
    prim = stage.GetPrimAtPath("/World/Objects/laptop/joints/lid_hinge")
    drive = UsdPhysics.DriveAPI(prim, "angular")
    assert drive.GetDampingAttr().Get() == pytest.approx(dyn.damping * math.pi / 180, rel=1e-6)
    assert prim.GetAttribute("newton:friction").Get() == pytest.approx(dyn.friction, rel=1e-6)
    assert prim.GetAttribute("physxJoint:armature").Get() == pytest.approx(dyn.armature, rel=1e-6)


def test_a_urdf_round_trip_keeps_masses_and_dynamics(tmp_path):
    obj = place(examples.door_with_handle()).object
    back = read_urdf(write_urdf(obj, tmp_path / "a" / "door.urdf"))
    for name in ("frame", "leaf", "handle"):
        assert back.inertials[name].isclose(obj.inertials[name], atol=1e-9)
    first, second = joint_dynamics(obj), joint_dynamics(back)
    for name, dyn in first.items():
        assert second[name].stiffness == pytest.approx(dyn.stiffness, rel=1e-9)
        assert second[name].friction == pytest.approx(dyn.friction, rel=1e-9, abs=1e-12)


# -- in MuJoCo ------------------------------------------------------------------------------------


def _solid(mesh: trimesh.Trimesh, mass: float) -> Inertial:
    x, y, z = mesh.extents
    inertia = mass / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])
    return Inertial(mass, com=mesh.bounds.mean(axis=0), inertia=inertia)


def _carcass_with(part_mass: float, button: bool) -> ArticulatedObject:
    """A 2 g button sliding in a 0.1 kg panel (no mass cap at play), or a 30 kg
    door hinged on a 40 kg carcass."""
    if button:
        base = _box((0.1, 0.02, 0.1))
        part = _box((0.01, 0.005, 0.01), (0.0, -0.0125, 0.0))
        joint = Joint("j", "prismatic", "base", "part", axis=(0, 1, 0), limits=(0.0, 0.004))
        base_mass = 0.1
    else:
        base = _box((1.0, 0.6, 1.0), (0.0, 0.0, 0.5))
        part = _box((0.6, 0.02, 1.0), (0.3, 0.0, 0.5))
        origin = make_transform(translation=(-0.5, -0.31, 0.0))
        joint = Joint("j", "revolute", "base", "part", origin=origin, axis=(0, 0, -1),
                      limits=(0.0, math.pi / 2))  # fmt: skip
        base_mass = 40.0
    links = (
        Link("base", base, inertial=_solid(base, base_mass)),
        Link("part", part, inertial=_solid(part, part_mass)),
    )
    return ArticulatedObject("o", links, (joint,))


@pytest.mark.sim
@pytest.mark.parametrize(("mass", "button"), [(0.002, True), (30.0, False)],
                         ids=["2 g button", "30 kg door"])  # fmt: skip
def test_a_button_and_a_door_reach_their_targets_alike(tmp_path, mass, button):
    """The written drive alone (no tuning): within 2 deg / 5 mm of 60 % of the range
    in 1 s, whatever the part weighs; with drives off it stays at rest."""
    pytest.importorskip("mujoco")
    from assetio import write_mjcf
    from assetio.sim import drive_mujoco

    obj = _carcass_with(mass, button)
    assert obj.inertials["part"].mass == mass  # as given: the cap does not bind
    path = write_mjcf(place(obj), tmp_path / "o.xml")
    lo, hi = obj.joint("j").limits
    target = lo + 0.6 * (hi - lo)
    driven = drive_mujoco(path, {"j": target}, seconds=1.0)
    tol = 0.005 if button else math.radians(2.0)
    assert driven.finite and abs(driven.q["j"] - target) < tol, driven.q
    still = drive_mujoco(path, {}, seconds=2.0, drives=False)
    assert abs(still.q["j"]) < (0.002 if button else math.radians(1.0))


@pytest.mark.sim
def test_a_lid_holds_with_drives_off_and_falls_without_friction(tmp_path):
    pytest.importorskip("mujoco")
    import mujoco

    from assetio import write_mjcf
    from assetio.sim import drive_mujoco

    lid = _hinged(1.0, 0.3, (1, 0, 0), (0.0, 0.2, 0.0), limits=(-math.pi / 2, math.pi / 2))
    path = write_mjcf(place(lid), tmp_path / "lid.xml")
    held = drive_mujoco(path, {}, seconds=2.0, drives=False).q["hinge"]
    assert abs(held) < math.radians(1.0), math.degrees(held)
    spec = mujoco.MjSpec.from_file(str(path))
    spec.joint("hinge").frictionloss = 0.0
    (tmp_path / "loose.xml").write_text(spec.to_xml())
    fallen = drive_mujoco(tmp_path / "loose.xml", {}, seconds=2.0, drives=False).q["hinge"]
    assert abs(fallen) > math.radians(45.0), math.degrees(fallen)
