"""Arms by robot name (ocp.arms.robots, docs/robots.md) against the example-robot-data package.

References: numeric Pinocchio (``pin.buildModelFromUrdf``, ``buildReducedModel``,
``buildGeomFromUrdf``) on the package's own URDF files, found here through
``importlib.metadata`` independently of ocp; the robot's masses read from the URDF's XML.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from conftest import MODELS, spec_data
from ocp.arms import load_arm, robots
from ocp.arms.robots import ROBOTS, arm_urdf, lock_joints, resolve
from ocp.arms.visuals import visuals
from ocp.errors import SpecError
from ocp.cli.runcopy import copy_spec
from ocp.pipeline import solve
from ocp.spec import ArmSpec, load, parse

DIST = metadata.distribution("example-robot-data")
SHARE = Path(DIST.locate_file("cmeel.prefix/share"))
PKG = SHARE / "example-robot-data" / "robots"
PANDA_PKG = PKG / "panda_description" / "urdf" / "panda.urdf"
PANDA_OURS = MODELS / "urdf" / "panda.urdf"
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _panda_package_locked() -> pin.Model:
    """The package's Panda with its fingers locked at 0 by Pinocchio itself (the reference)."""
    full = pin.buildModelFromUrdf(str(PANDA_PKG))
    ids = [full.getJointId(j) for j in FINGERS]
    return pin.buildReducedModel(full, ids, pin.neutral(full))


def test_resolve_finds_every_robot_of_the_package():
    assert DIST.version == "6.0.0"
    for name, entry in ROBOTS.items():
        files = resolve(name)
        assert files.urdf == (PKG / entry.folder / entry.file).resolve()
        assert (files.package, files.version) == ("example-robot-data", "6.0.0")
        full = pin.buildModelFromUrdf(str(files.urdf))
        arm = load_arm(name, ArmSpec(robot=name, frame=entry.frames[0]), ".")
        assert arm.nq == full.nq - len(entry.locked), name
        for frame in entry.frames:
            assert full.existFrame(frame), (name, frame)


def test_locked_joints_are_pinocchios_reduced_model():
    ref = _panda_package_locked()
    ours = pin.buildModelFromXML(lock_joints(PANDA_PKG.read_text(), FINGERS))
    assert (ours.nq, ref.nq) == (7, 7)
    rng = np.random.default_rng(1)
    d1, d2 = ours.createData(), ref.createData()
    for _ in range(20):
        q = rng.uniform(ref.lowerPositionLimit, ref.upperPositionLimit)
        dq, ddq = rng.normal(size=7), rng.normal(size=7)
        np.testing.assert_allclose(pin.rnea(ours, d1, q, dq, ddq), pin.rnea(ref, d2, q, dq, ddq), atol=1e-10)


def test_visual_meshes_are_the_package_files_pinocchio_finds():
    for name in ("panda", "ur5", "xarm7"):
        urdf = resolve(name).urdf
        geom = pin.buildGeomFromUrdf(pin.buildModelFromUrdf(str(urdf)), str(urdf), pin.GeometryType.VISUAL,
                                     package_dirs=[str(SHARE)])
        expected = sorted(str(Path(o.meshPath).resolve()) for o in geom.geometryObjects)
        got = visuals(urdf)
        assert all(v.mesh is not None and v.mesh.is_file() and v.mesh.is_absolute() for v in got)
        assert sorted(str(v.mesh) for v in got) == expected, name
    hand = [v for v in visuals(resolve("panda").urdf) if v.link == "panda_hand"]
    assert [v.mesh.name for v in hand] == ["hand.dae"] and hand[0].scale == (1.0, 1.0, 1.0)


@pytest.mark.parametrize("arm, message", [
    ({"robot": "pnada", "frame": "x"}, "got 'pnada' (did you mean 'panda'?)"),
    ({"robot": "ur6", "frame": "x"}, "expected one of panda, ur3, ur5, ur10, xarm7, z1, so100, so101"),
    ({"robot": "kinova", "frame": "x"}, "continuous joints"),
    ({"robot": "ur5", "urdf": "urdf/ur5.urdf", "frame": "tool0"}, "exactly one of urdf (a file) or robot"),
    ({"frame": "tool0"}, "got neither"),
])
def test_robot_errors_name_the_yaml_path(arm, message):
    data = spec_data("spatial_three_arm")
    data["contacts"][1]["arm"] = {**arm, "base": data["contacts"][1]["arm"]["base"]}
    with pytest.raises(SpecError) as err:
        parse(data, MODELS)
    assert err.value.path == "contacts[1].arm.robot"
    assert message in str(err.value)


def test_without_the_package_robot_says_how_to_install(monkeypatch):
    monkeypatch.setattr(robots, "_distribution", lambda: None)
    with pytest.raises(SpecError, match=r"pip install 'ocp-nominals\[robots\]'") as err:
        arm_urdf({"robot": "ur5", "frame": "tool0"}, ".", "contacts[0].arm")
    assert err.value.path == "contacts[0].arm.robot"
    # a URDF file needs no package
    assert arm_urdf({"urdf": "urdf/ur5.urdf", "frame": "contact"}, MODELS).path == MODELS / "urdf/ur5.urdf"


def test_panda_matches_the_package_kinematics_and_limits():
    """Flange and hand TCP at 50 configurations; limits; masses; inertias (docs/robots.md)."""
    ours, pkg = pin.buildModelFromUrdf(str(PANDA_OURS)), _panda_package_locked()
    d_o, d_p = ours.createData(), pkg.createData()
    rng = np.random.default_rng(0)
    worst = {f: 0.0 for f in ("panda_link8", "panda_hand_tcp", "panda_link4")}
    for _ in range(50):
        q = rng.uniform(ours.lowerPositionLimit, ours.upperPositionLimit)
        pin.framesForwardKinematics(ours, d_o, q)
        pin.framesForwardKinematics(pkg, d_p, q)
        for f in worst:
            M = d_o.oMf[ours.getFrameId(f)].inverse() * d_p.oMf[pkg.getFrameId(f)]
            worst[f] = max(worst[f], np.linalg.norm(pin.log6(M).vector))
    assert max(worst.values()) < 1e-12, worst
    for attr in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit", "effortLimit"):
        np.testing.assert_array_equal(getattr(ours, attr), getattr(pkg, attr))
    # links 2-6: the same inertial parameters (Gaz et al. 2019 in both)
    for j in range(2, 7):
        np.testing.assert_allclose(ours.inertias[j].toDynamicParameters(), pkg.inertias[j].toDynamicParameters(),
                                   atol=1e-12)
    # link 1: the same mass and inertia about the centre of mass; the centre of mass 0.04762 m
    # lower in the package (along joint 1's axis: no joint torque sees it, see below)
    a, b = ours.inertias[1], pkg.inertias[1]
    assert a.mass == b.mass
    np.testing.assert_allclose(a.inertia, b.inertia, atol=1e-12)
    np.testing.assert_allclose(b.lever - a.lever, [0.0, 0.0, -0.04762], atol=1e-12)
    # link 7: the package's body carries the Franka Hand and its fingers (fixed to the flange)
    xml = ET.parse(PANDA_PKG).getroot()
    mass = {ln.get("name"): float(ln.find("inertial/mass").get("value"))
            for ln in xml.iter("link") if ln.find("inertial") is not None}
    hand = mass["panda_hand"] + mass["panda_leftfinger"] + mass["panda_rightfinger"]
    assert hand == pytest.approx(0.76, abs=1e-12)
    assert pkg.inertias[7].mass - ours.inertias[7].mass == pytest.approx(hand, abs=1e-12)


def test_panda_torques_differ_only_by_the_hand():
    """With the package's link 7 (link, hand, fingers) swapped for ours, the torques agree."""
    ours, pkg = pin.buildModelFromUrdf(str(PANDA_OURS)), _panda_package_locked()
    swapped = pkg.copy()
    swapped.inertias[7] = ours.inertias[7]
    rng = np.random.default_rng(2)
    datas = [m.createData() for m in (ours, swapped, pkg)]
    hand_effect = 0.0
    for _ in range(50):
        q = rng.uniform(ours.lowerPositionLimit, ours.upperPositionLimit)
        dq, ddq = rng.normal(size=7), rng.normal(size=7)
        t_o, t_s, t_p = (pin.rnea(m, d, q, dq, ddq) for m, d in zip((ours, swapped, pkg), datas))
        np.testing.assert_allclose(t_s, t_o, atol=1e-10)
        hand_effect = max(hand_effect, np.abs(t_p - t_o).max())
    assert hand_effect > 1.0  # the hand's 0.76 kg at the flange: N*m, not round-off


def _by_robot(name: str, swap: dict[str, tuple[str, str]], dt: float = 0.02) -> tuple[dict, dict]:
    """``models/<name>.yaml`` data on a coarse grid, as given (urdf:) and by robot name."""
    given = spec_data(name)
    given["dt"] = dt
    named = yaml.safe_load(yaml.safe_dump(given))
    for c in named["contacts"]:
        robot, frame = swap[c["arm"].pop("urdf")]
        c["arm"].update(robot=robot, frame=frame)
    return given, named


@pytest.mark.heavy
def test_ur5_by_name_solves_as_the_shipped_ur5():
    """models/urdf/ur5.urdf is the package's joint-limited UR5 with a contact frame at tool0."""
    given, named = _by_robot("spatial_three_arm", {"urdf/ur5.urdf": ("ur5", "tool0")})
    ref, nom = solve(parse(given, MODELS), method="book"), solve(parse(named, MODELS), method="book")
    assert nom.meta.status.ok
    cols = nom.names("q.") + nom.names("dq.") + nom.names("tau.")
    assert len(nom.names("tau.")) == 18 and cols == ref.names("q.") + ref.names("dq.") + ref.names("tau.")
    for k in cols:
        np.testing.assert_allclose(nom[k], ref[k], atol=1e-9, err_msg=k)


@pytest.mark.heavy
def test_panda_by_name_solves_with_the_same_joints():
    """Two package Pandas (flange panda_link8) and a package UR5: the joints of the shipped spec;
    the Panda torques differ by the hand's, recomputed by numeric Pinocchio."""
    swap = {"urdf/ur5.urdf": ("ur5", "tool0"), "urdf/panda.urdf": ("panda", "panda_link8")}
    given, named = _by_robot("two_panda_ur5", swap)
    ref, nom = solve(parse(given, MODELS), method="book"), solve(parse(named, MODELS), method="book")
    assert nom.meta.status.ok
    for k in nom.names("q.") + nom.names("dq.") + nom.names("ddq.") + nom.names("tau.ur5."):
        np.testing.assert_allclose(nom[k], ref[k], atol=1e-9, err_msg=k)
    ours, pkg = pin.buildModelFromUrdf(str(PANDA_OURS)), _panda_package_locked()
    d_o, d_p = ours.createData(), pkg.createData()  # the bases only turn about z: gravity -z
    for arm in ("panda_left", "panda_right"):
        q, dq, ddq = (np.column_stack([nom[n] for n in nom.names(f"{k}.{arm}.")]) for k in ("q", "dq", "ddq"))
        tau, tau_ref = (np.column_stack([r[n] for n in r.names(f"tau.{arm}.")]) for r in (nom, ref))
        hand = np.array([pin.rnea(pkg, d_p, *x) - pin.rnea(ours, d_o, *x) for x in zip(q, dq, ddq)])
        np.testing.assert_allclose(tau - tau_ref, hand, atol=1e-8)
        assert np.abs(hand).max() > 1.0


def test_a_run_records_the_package_instead_of_copying_it(tmp_path):
    _, named = _by_robot("spatial_three_arm", {"urdf/ur5.urdf": ("ur5", "tool0")})
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(named))
    spec = load(tmp_path / "s.yaml")
    about = copy_spec(spec, tmp_path / "run")
    assert about["packages"] == {"example-robot-data": "6.0.0"}
    assert sorted(p.name for p in (tmp_path / "run" / "spec").rglob("*") if p.is_file()) == ["s.yaml"]
    assert load(tmp_path / "run" / about["file"]).hash == spec.hash
    # a spec with urdf: keeps its hash and its dump (no robot key)
    given = load(MODELS / "spatial_three_arm.yaml")
    assert "robot" not in given.model_dump()["contacts"][0]["arm"]
    assert "packages" not in copy_spec(given, tmp_path / "run2")
