"""``ocp export``: the rosbag2 and the JointTrajectory YAML files against the nominal's own columns.

Every expected value comes from ``nominal.csv`` read with ``np.loadtxt`` (written with
``%.17g``, so it round-trips the doubles exactly), never from the export's own code; the bag is
read back with rosbags' own ``Reader`` and typestore.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import MODELS, spec_data
from ocp.cli import main
from ocp.errors import SolveError

import rosbags  # noqa: E402,F401  (the test extra installs it: a missing one is an error, not a skip)
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

STORE = get_typestore(Stores.ROS2_JAZZY)
START_NS = 1_700_000_000_250_000_000


def _solve(tmp, name: str, dt: float, *extra: str) -> Path:
    models = tmp / f"{name}_spec"
    if not models.exists():
        shutil.copytree(MODELS / "urdf", models / "urdf")
        data = spec_data(name)
        data["dt"] = dt  # a coarser grid than shipped: the export is checked per sample
        (models / f"{name}.yaml").write_text(yaml.safe_dump(data))
    out = tmp / f"{name}{'_'.join(('', *extra)).replace('-', '')}"
    assert main(["solve", str(models / f"{name}.yaml"), "--method", "book", "--no-plots",
                 "--out", str(out), *extra]) == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The book example and the planar two-arm example solved (with joints), each exported as a
    rosbag2 and as JointTrajectory YAML; a failed run and a run without joints."""
    tmp = tmp_path_factory.mktemp("export")
    out = {"line": _solve(tmp, "book_linear", 0.005), "planar": _solve(tmp, "planar_two_arm", 0.01),
           "no_joints": _solve(tmp, "book_linear", 0.005, "--no-joints")}
    from ocp.results.nominal import write_failure

    out["failed"] = tmp / "failed"
    write_failure(out["failed"], SolveError("the book method diverged"))
    for kind in ("line", "planar"):
        assert main(["export", str(out[kind]), "--format", "rosbag2", "--out", str(tmp / f"{kind}_bag")]) == 0
        assert main(["export", str(out[kind]), "--format", "joint-trajectory",
                     "--out", str(tmp / f"{kind}_jt")]) == 0
        out[f"{kind}_bag"], out[f"{kind}_jt"] = tmp / f"{kind}_bag", tmp / f"{kind}_jt"
    assert main(["export", str(out["planar"]), "--format", "rosbag2", "--start", "1700000000.25",
                 "--storage", "sqlite3", "--out", str(tmp / "planar_bag_start")]) == 0
    out["planar_bag_start"] = tmp / "planar_bag_start"
    out["tmp"] = tmp
    return out


def columns(folder: Path) -> dict[str, np.ndarray]:
    """The columns of ``folder/nominal.csv``, read independently of the project's reader."""
    path = folder / "nominal.csv"
    names = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {n: data[:, k] for k, n in enumerate(names)}


def expected_ns(t: np.ndarray, start: int = 0) -> list[int]:
    return [start + int(round(x * 1e9)) for x in t]


def joints_of(cols: dict, arm: str) -> list[str]:
    return [n.split(".")[2] for n in cols if n.startswith(f"q.{arm}.")]


def messages(bag: Path) -> dict[str, list]:
    """``{topic: [(log time ns, message)]}`` read with rosbags' own Reader."""
    out: dict[str, list] = {}
    with Reader(bag) as reader:
        for conn, ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ns, STORE.deserialize_cdr(raw, conn.msgtype)))
        out["__types__"] = {c.topic: c.msgtype for c in reader.connections}
    return out


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


# ------------------------------------------------------------------ rosbag2

@pytest.mark.parametrize("kind", ["line", "planar"])
def test_joint_states_are_the_nominal_at_every_sample(runs, kind):
    cols = columns(runs[kind])
    msgs = messages(runs[f"{kind}_bag"])
    arms = sorted({n.split(".")[1] for n in cols if n.startswith("q.")})
    assert arms == ["arm1", "arm2"]
    for arm in arms:
        names = joints_of(cols, arm)
        states = msgs[f"/{arm}/joint_states"]
        assert msgs["__types__"][f"/{arm}/joint_states"] == "sensor_msgs/msg/JointState"
        assert len(states) == cols["t"].size
        assert [ns for ns, _ in states] == expected_ns(cols["t"])
        assert [stamp_ns(m.header) for _, m in states] == expected_ns(cols["t"])
        for field, col in (("position", "q"), ("velocity", "dq"), ("effort", "tau")):
            got = np.array([getattr(m, field) for _, m in states])
            want = np.column_stack([cols[f"{col}.{arm}.{j}"] for j in names])
            assert got.dtype == np.float64 and np.array_equal(got, want), (arm, field)
        assert all(list(m.name) == names for _, m in states)


def test_wrenches_are_F_in_the_space_rows(runs):
    for kind, rows in (("line", {"z": ("force", "z")}),
                       ("planar", {"x": ("force", "x"), "z": ("force", "z"), "ry": ("torque", "y")})):
        cols = columns(runs[kind])
        msgs = messages(runs[f"{kind}_bag"])
        for contact in ("arm1", "arm2"):
            wrenches = msgs[f"/{contact}/wrench"]
            assert msgs["__types__"][f"/{contact}/wrench"] == "geometry_msgs/msg/WrenchStamped"
            assert [stamp_ns(m.header) for _, m in wrenches] == expected_ns(cols["t"])
            assert {m.header.frame_id for _, m in wrenches} == {f"{contact}_aligned"}
            for part in ("force", "torque"):
                for axis in "xyz":
                    got = np.array([getattr(getattr(m.wrench, part), axis) for _, m in wrenches])
                    coord = next((c for c, pa in rows.items() if pa == (part, axis)), None)
                    want = cols[f"F.{contact}.{coord}"] if coord else np.zeros_like(got)
                    assert np.array_equal(got, want), (kind, contact, part, axis)


def _tf(msgs, child: str) -> list:
    out = []
    for ns, m in msgs["/tf"]:
        found = [x for x in m.transforms if x.child_frame_id == child]
        assert len(found) == 1, child
        out.append((ns, found[0]))
    return out


def test_tf_of_the_object_is_its_pose_rotation_about_plus_y(runs):
    cols = columns(runs["planar"])
    msgs = messages(runs["planar_bag"])
    tfs = _tf(msgs, "object")
    assert len(msgs["/tf"]) == cols["t"].size
    assert [ns for ns, _ in tfs] == expected_ns(cols["t"])
    assert {x.header.frame_id for _, x in tfs} == {"world"}
    assert [stamp_ns(x.header) for _, x in tfs] == expected_ns(cols["t"])
    tr = np.array([[x.transform.translation.x, x.transform.translation.y, x.transform.translation.z]
                   for _, x in tfs])
    assert np.array_equal(tr[:, 0], cols["Y.object.x"]) and np.array_equal(tr[:, 2], cols["Y.object.z"])
    assert not tr[:, 1].any()
    theta = cols["Y.object.ry"]
    assert np.ptp(theta) > 0.3  # the object turns by 0.4 rad: the check below can fail
    q = np.array([[x.transform.rotation.x, x.transform.rotation.y, x.transform.rotation.z,
                   x.transform.rotation.w] for _, x in tfs])
    want = np.column_stack([0 * theta, np.sin(theta / 2), 0 * theta, np.cos(theta / 2)])
    np.testing.assert_allclose(q, want, rtol=0, atol=1e-15)
    # docs/spec.md: a positive θ turns the body x axis towards −z
    x_axis = np.column_stack([1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2), 2 * (q[:, 0] * q[:, 1] + q[:, 3] * q[:, 2]),
                              2 * (q[:, 0] * q[:, 2] - q[:, 3] * q[:, 1])])
    np.testing.assert_allclose(x_axis, np.column_stack([np.cos(theta), 0 * theta, -np.sin(theta)]),
                               rtol=0, atol=1e-14)


def test_tf_of_every_node_and_the_aligned_contact_frames(runs):
    for kind in ("line", "planar"):
        cols = columns(runs[kind])
        msgs = messages(runs[f"{kind}_bag"])
        for node in ("arm1", "arm2", "object"):
            tfs = _tf(msgs, node)
            assert np.array_equal([x.transform.translation.z for _, x in tfs], cols[f"Y.{node}.z"])
        for contact in ("arm1", "arm2"):
            aligned = _tf(msgs, f"{contact}_aligned")
            assert np.array_equal([x.transform.translation.z for _, x in aligned], cols[f"Y.{contact}.z"])
            assert {(x.transform.rotation.x, x.transform.rotation.y, x.transform.rotation.z,
                     x.transform.rotation.w) for _, x in aligned} == {(0.0, 0.0, 0.0, 1.0)}
        if kind == "line":  # (0, 0, z), no rotation
            tfs = _tf(msgs, "object")
            assert {(x.transform.translation.x, x.transform.translation.y, x.transform.rotation.w)
                    for _, x in tfs} == {(0.0, 0.0, 1.0)}


def test_start_shifts_every_stamp_and_sqlite3_storage(runs):
    cols = columns(runs["planar"])
    bag = runs["planar_bag_start"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "sqlite3" and meta["version"] == 8
    msgs = messages(bag)
    for topic in ("/arm1/joint_states", "/arm2/wrench", "/tf"):
        assert [ns for ns, _ in msgs[topic]] == expected_ns(cols["t"], START_NS)
    assert [stamp_ns(m.header) for _, m in msgs["/arm2/joint_states"]] == expected_ns(cols["t"], START_NS)
    got = np.array([m.position for _, m in msgs["/arm2/joint_states"]])
    assert np.array_equal(got[:, 1], cols["q.arm2.joint2"])


def test_the_bag_folder_holds_the_bag_and_the_tools_record(runs):
    bag = runs["planar_bag"]
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "planar_bag.mcap", "summary.json"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["relative_file_paths"] == ["planar_bag.mcap"]
    record = json.loads((bag / "summary.json").read_text())
    assert record["export"] == "rosbag2" and record["tool"] == "ocp-nominals"
    assert set(record["manifest"]) == {"metadata.yaml", "planar_bag.mcap"}
    assert record["source"]["spec_name"] == "planar_two_arm"
    assert record["topics"]["/tf"] == "tf2_msgs/msg/TFMessage"


# ------------------------------------------------------------------ JointTrajectory YAML

@pytest.mark.parametrize("kind", ["line", "planar"])
def test_joint_trajectory_yaml_is_the_nominal(runs, kind):
    cols = columns(runs[kind])
    folder = runs[f"{kind}_jt"]
    assert sorted(p.name for p in folder.iterdir()) == ["arm1.yaml", "arm2.yaml", "summary.json"]
    for arm in ("arm1", "arm2"):
        traj = yaml.safe_load((folder / f"{arm}.yaml").read_text())
        names = joints_of(cols, arm)
        assert traj["joint_names"] == names
        assert traj["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "world"}
        points = traj["points"]
        assert len(points) == cols["t"].size
        for field, col in (("positions", "q"), ("velocities", "dq"), ("accelerations", "ddq"), ("effort", "tau")):
            got = np.array([p[field] for p in points], dtype=float)
            want = np.column_stack([cols[f"{col}.{arm}.{j}"] for j in names])
            assert np.array_equal(got, want), (arm, field)
        got_ns = [p["time_from_start"]["sec"] * 1_000_000_000 + p["time_from_start"]["nanosec"] for p in points]
        assert got_ns == expected_ns(cols["t"])
        assert all(0 <= p["time_from_start"]["nanosec"] < 1_000_000_000 for p in points)
        assert set(points[0]) == {"positions", "velocities", "accelerations", "effort", "time_from_start"}


# ------------------------------------------------------------------ refusals and replacement

def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("ocp"), err
    return err


@pytest.mark.parametrize("fmt", ["rosbag2", "joint-trajectory"])
def test_a_failed_run_and_a_run_without_joints_are_refused(runs, fmt, tmp_path, capsys):
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["export", str(runs["failed"]), "--format", fmt, "--out", str(out)]) == 2
    assert "failed" in _one_line_error(capsys)
    assert main(["export", str(runs["no_joints"]), "--format", fmt, "--out", str(out)]) == 2
    assert "--no-joints" in _one_line_error(capsys)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == []


def test_an_unrelated_existing_path_is_refused_and_left_as_it_was(runs, tmp_path, capsys):
    file = tmp_path / "notes.txt"
    file.write_text("mine")
    other = tmp_path / "other"
    other.mkdir()
    (other / "data.csv").write_text("1,2\n")
    capsys.readouterr()
    for out in (file, other, runs["planar"], runs["planar"] / "bag", runs["line"]):
        before = sorted((p.relative_to(out).as_posix(), p.stat().st_mtime_ns) for p in out.rglob("*")) \
            if out.is_dir() else None
        for fmt in ("rosbag2", "joint-trajectory"):
            assert main(["export", str(runs["planar"]), "--format", fmt, "--out", str(out)]) == 2, out
            assert "--out" in _one_line_error(capsys)
        if out.is_dir():
            assert sorted((p.relative_to(out).as_posix(), p.stat().st_mtime_ns) for p in out.rglob("*")) == before
    assert file.read_text() == "mine" and not (runs["planar"] / "bag").exists()
    assert not any(p.name.startswith(".notes.txt") for p in tmp_path.iterdir())


def test_a_bad_format_is_refused(runs, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["export", str(runs["planar"]), "--format", "csv", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2 and "--format" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["export", str(runs["planar"]), "--format", "rosbag2", "--start", "-1", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert not (tmp_path / "x").exists()


def test_an_earlier_export_is_replaced_whole(runs, capsys):
    out = runs["tmp"] / "again"
    assert main(["export", str(runs["line"]), "--format", "rosbag2", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"wrote {out}: again.mcap, metadata.yaml, summary.json"
    assert main(["export", str(runs["planar"]), "--format", "joint-trajectory", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert printed[-1] == f"wrote {out}: arm1.yaml, arm2.yaml, summary.json"
    assert sorted(p.name for p in out.iterdir()) == ["arm1.yaml", "arm2.yaml", "summary.json"]
    assert len(yaml.safe_load((out / "arm1.yaml").read_text())["joint_names"]) == 3
    assert not [p for p in runs["tmp"].iterdir() if p.name.startswith(".again.") and p.is_dir()]


def test_without_rosbags_the_command_says_how_to_install_it(runs, tmp_path, monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "rosbags.typesys", None)  # an import of it raises ImportError
    capsys.readouterr()
    assert main(["export", str(runs["planar"]), "--format", "rosbag2", "--out", str(tmp_path / "bag")]) == 2
    assert "pip install" in _one_line_error(capsys)
    assert not (tmp_path / "bag").exists()


def test_the_command_lines_choices_are_the_librarys():
    import ocp.cli.export as cli_export
    import ocp.outputs.export as export
    from ocp.outputs.export import rosbag2

    assert cli_export.FORMATS == export.FORMATS and cli_export.STORAGES == rosbag2.STORAGES


# ------------------------------------------------------------------ the orientation conversion

def test_quaternion_of_rotation_vectors_at_and_away_from_identity_and_a_half_turn():
    from ocp.outputs.export.rosbag2 import quaternion
    from ocp.core.rotations import np_rotvec_to_matrix

    rng = np.random.default_rng(3)
    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([[0.0, 1e-9, 1e-4, np.pi - 1e-6, np.pi], rng.uniform(0, np.pi, 35)])
    for u, th in zip(axes, angles):
        q = quaternion(np_rotvec_to_matrix(th * u))
        want = np.concatenate([np.sin(th / 2) * u, [np.cos(th / 2)]])
        # at a half-turn q and -q are one rotation (w = 0); near it the matrix fixes the axis
        # to about 1e-16 / (π - θ)
        err = min(np.abs(q - want).max(), np.abs(q + want).max()) if th > 3.1 else np.abs(q - want).max()
        assert err < (1e-9 if th > 3.1 else 1e-14), (th, u, err)
        assert q[3] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-15


def test_spatial_frames_are_the_rotation_vector_and_wrenches_force_then_torque():
    """The spatial rows, on a nominal made here (no spatial solve): the frame's rotation is the
    rotation vector (rx, ry, rz), F's six components are force then torque."""
    from types import SimpleNamespace

    from ocp.outputs.export.rosbag2 import frames, wrenches
    from ocp.results.nominal import Meta, Nominal

    t = np.linspace(0.0, 1.0, 5)
    coords = ("x", "y", "z", "rx", "ry", "rz")
    rng = np.random.default_rng(7)
    cols, units = {}, {}
    for kind, unit in (("Y", ("m", "rad")), ("dY", ("m/s", "rad/s")), ("ddY", ("m/s^2", "rad/s^2"))):
        for node in ("arm1", "object"):
            for k, c in enumerate(coords):
                cols[f"{kind}.{node}.{c}"] = rng.uniform(-1.0, 1.0, t.size)
                units[f"{kind}.{node}.{c}"] = unit[k >= 3]
    for k, c in enumerate(coords):
        cols[f"F.arm1.{c}"] = rng.uniform(-50.0, 50.0, t.size)
        units[f"F.arm1.{c}"] = ("N", "N*m")[k >= 3]
    nom = Nominal(t=t, columns=cols, units=units, phases=(), space="spatial", nodes=("arm1", "object"),
                  contacts=("arm1",), meta=Meta(method="book", status="solved"))
    source = SimpleNamespace(nominal=nom)
    got = frames(source)["object"]
    a = np.column_stack([cols[f"Y.object.{c}"] for c in ("rx", "ry", "rz")])
    th = np.linalg.norm(a, axis=1)
    want = np.column_stack([np.sin(th / 2)[:, None] * a / th[:, None], np.cos(th / 2)])
    assert np.array_equal(got[:, :3], np.column_stack([cols[f"Y.object.{c}"] for c in "xyz"]))
    np.testing.assert_allclose(got[:, 3:], want, rtol=0, atol=1e-15)
    w = wrenches(source)["arm1"]
    assert np.array_equal(w, np.column_stack([cols[f"F.arm1.{c}"] for c in coords]))
