"""A nominal as a rosbag2: joint states, contact wrenches and the node frames, one message of
each per output sample (docs/ros2.md).

Written with the pure-Python ``rosbags`` package (no ROS installation), message types of its
ROS 2 Jazzy typestore (``sensor_msgs``, ``geometry_msgs`` and ``tf2_msgs`` are the same in
Humble and Jazzy, type hashes included), rosbag2 format version 8, MCAP storage by default
(SQLite 3 on request).  Topics:

- ``/<arm>/joint_states``: ``sensor_msgs/msg/JointState``; ``name`` the arm's joint names,
  ``position``/``velocity``/``effort`` the columns ``q``/``dq``/``tau`` (m or rad, m/s or
  rad/s, N or N*m), exact doubles;
- ``/<contact>/wrench``: ``geometry_msgs/msg/WrenchStamped``; the contact's ``F`` (N, N*m),
  world axes, applied at the contact node, so its frame is ``<contact>_aligned``: the contact
  node's origin with the world's axes.  Line ``z`` is ``force.z``; planar ``x, z, ry`` are
  ``force.x, force.z, torque.y``; spatial ``x y z rx ry rz`` are force then torque;
- ``/tf``: ``tf2_msgs/msg/TFMessage``, per sample one transform per node (contacts, then the
  object) from the world frame to the node's frame, and one per contact to
  ``<contact>_aligned``.  The node frame is the project's own (:meth:`ocp.core.space.Space.frame`):
  line (0, 0, z); planar (x, 0, z) turned by θ about +y; spatial a rotation vector.

Every stamp (the header's and the bag's log time) is ``start`` plus the sample's time ``t``,
in integer nanoseconds (t = 0 s is stamp ``start``, 0 by default).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ocp.core.space import Space
from ocp.outputs.export.source import ExportError, Source, split_ns, stamps_ns
from ocp.outputs.export.target import staging

#: rosbag2 metadata version written (what ROS 2 Iron writes; Jazzy and later read it).
BAG_VERSION = 8
#: Storage plugins offered, the first the default.
STORAGES = ("mcap", "sqlite3")
#: Suffix of the frame at a contact node with the world's axes (where its wrench applies).
ALIGNED = "_aligned"


def topics(source: Source) -> dict[str, str]:
    """``{topic: message type}`` of the bag of ``source``, in the order they are written."""
    out = {f"/{arm}/joint_states": "sensor_msgs/msg/JointState" for arm in source.arms}
    out.update({f"/{c}/wrench": "geometry_msgs/msg/WrenchStamped" for c in source.nominal.contacts})
    out["/tf"] = "tf2_msgs/msg/TFMessage"
    return out


def quaternion(R: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix, ``w >= 0`` (Shepperd's method:
    from the largest of the four diagonal combinations, so no branch divides by a small number)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    d = (tr, R[0, 0], R[1, 1], R[2, 2])
    k = int(np.argmax(d))
    if k == 0:
        w = 0.5 * np.sqrt(1.0 + tr)
        q = np.array([(R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
                      (R[1, 0] - R[0, 1]) / (4 * w), w])
    else:
        i, j, m = k - 1, k % 3, (k + 1) % 3
        v = np.zeros(3)
        v[i] = 0.5 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[m, m])
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[m] = (R[m, i] + R[i, m]) / (4 * v[i])
        q = np.array([*v, (R[m, j] - R[j, m]) / (4 * v[i])])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def frames(source: Source) -> dict[str, np.ndarray]:
    """Per node, an array (N, 7) of its frame in the world: translation (m) then quaternion
    ``(x, y, z, w)``, from the node's pose columns ``Y`` by :meth:`ocp.core.space.Space.frame`."""
    nom = source.nominal
    space = Space.of(nom.space)
    out = {}
    for node in nom.nodes:
        Y = nom.block("Y", node)
        rows = []
        for y in Y:
            p, R = space.frame(y)
            rows.append(np.concatenate([np.asarray(p, dtype=float), quaternion(R)]))
        out[node] = np.array(rows)
    return out


def wrenches(source: Source) -> dict[str, np.ndarray]:
    """Per contact, an array (N, 6) of its ``F`` as (force; torque), world axes (N, N*m): the
    space's coordinates put in their rows by :meth:`ocp.core.space.Space.embed6`, the others 0."""
    nom = source.nominal
    space = Space.of(nom.space)
    return {c: space.embed6(nom.block("F", c)) for c in nom.contacts}


def _typestore():
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ExportError("--format rosbag2 needs the rosbags package: pip install "
                          "'ocp-nominals[ros]' (or pip install rosbags==0.11.9)") from None
    return get_typestore(Stores.ROS2_JAZZY)


def write_bag(source: Source, bag: Path, start_ns: int = 0, frame_id: str = "world",
              storage: str = "mcap") -> None:
    """Write the rosbag2 of ``source`` at the new path ``bag`` (the folder is created).

    Parameters
    ----------
    source : Source
    bag : Path
        Must not exist; its storage file is named after it (``<bag name>.mcap`` or ``.db3``).
    start_ns : int
        The stamp of t = 0 s, ns since the Unix epoch.
    frame_id : str
        The world frame of the transforms.
    storage : {"mcap", "sqlite3"}
    """
    store = _typestore()
    from rosbags.rosbag2 import StoragePlugin, Writer

    T = store.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    JointState, Vector3 = T["sensor_msgs/msg/JointState"], T["geometry_msgs/msg/Vector3"]
    Wrench, WrenchStamped = T["geometry_msgs/msg/Wrench"], T["geometry_msgs/msg/WrenchStamped"]
    Transform, TransformStamped = T["geometry_msgs/msg/Transform"], T["geometry_msgs/msg/TransformStamped"]
    Quaternion, TFMessage = T["geometry_msgs/msg/Quaternion"], T["tf2_msgs/msg/TFMessage"]

    nom = source.nominal
    stamps = stamps_ns(nom.t, start_ns)
    joints = {arm: {k: source.joints(k, arm) for k in ("q", "dq", "tau")} for arm in source.arms}
    wrench, frame = wrenches(source), frames(source)
    contacts = set(nom.contacts)

    def transform(header, child, v, q):
        return TransformStamped(header=header, child_frame_id=child, transform=Transform(
            translation=Vector3(x=v[0], y=v[1], z=v[2]),
            rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))

    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    with Writer(bag, version=BAG_VERSION, storage_plugin=plugin) as writer:
        conns = {topic: writer.add_connection(topic, kind, typestore=store)
                 for topic, kind in topics(source).items()}

        def put(topic, msg, ns):
            writer.write(conns[topic], ns, store.serialize_cdr(msg, msg.__msgtype__))

        for k, ns in enumerate(stamps):
            sec, nsec = split_ns(ns)
            stamp = Time(sec=sec, nanosec=nsec)
            for arm, names in source.arms.items():
                cols = joints[arm]
                put(f"/{arm}/joint_states", JointState(
                    header=Header(stamp=stamp, frame_id=""), name=list(names),
                    position=cols["q"][k].copy(), velocity=cols["dq"][k].copy(),
                    effort=cols["tau"][k].copy()), ns)
            for c in nom.contacts:
                w = wrench[c][k]
                put(f"/{c}/wrench", WrenchStamped(
                    header=Header(stamp=stamp, frame_id=c + ALIGNED),
                    wrench=Wrench(force=Vector3(x=w[0], y=w[1], z=w[2]),
                                  torque=Vector3(x=w[3], y=w[4], z=w[5]))), ns)
            world = Header(stamp=stamp, frame_id=frame_id)
            tfs = [transform(world, n, frame[n][k, :3], frame[n][k, 3:]) for n in nom.nodes]
            tfs += [transform(world, n + ALIGNED, frame[n][k, :3], (0.0, 0.0, 0.0, 1.0))
                    for n in nom.nodes if n in contacts]
            put("/tf", TFMessage(transforms=tfs), ns)


def build(source: Source, folder: Path, name: str, start_ns: int = 0, frame_id: str = "world",
          storage: str = "mcap") -> list[str]:
    """Write the bag's files into the private export ``folder`` (:func:`ocp.outputs.export.target.write_export`),
    the storage file named ``<name>`` like the bag; return the names of the bag's files."""
    with staging(folder, name) as bag:
        write_bag(source, bag, start_ns, frame_id, storage)
    return sorted(n for n in os.listdir(folder) if n != ".staging")
