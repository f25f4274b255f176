"""A small COLLADA (``.dae``) triangle reader, for meshes coal does not load whole.

coal 3.0.3 (through which Pinocchio loads meshes) appends every mesh of a COLLADA node's
vertices but gives the node's second and later meshes (one per material) their triangles'
vertex indices unshifted, so those triangles join the wrong vertices; the symptom is vertices
that no triangle uses.  :mod:`ocp.outputs.animate.meshes` then reads the file here instead: the
``<triangles>`` and ``<polylist>`` of each ``<geometry>`` instanced by the visual scene's nodes,
placed by the nodes' ``<matrix>``, ``<translate>``, ``<rotate>`` and ``<scale>``, in metres
(``<unit meter>``) with z up (``<up_axis>``, as ROS viewers read it).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

__all__ = ["read_dae"]


def _tag(el) -> str:
    return el.tag.rsplit("}", 1)[-1]


def _kids(el, name):
    return [c for c in el if _tag(c) == name]


def _floats(text) -> np.ndarray:
    return np.array((text or "").split(), dtype=float)


def _mesh(geometry) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices, triangles) of a ``<geometry>``'s ``<mesh>`` (its primitives joined)."""
    mesh = next(iter(_kids(geometry, "mesh")), None)
    if mesh is None:
        return None
    sources = {}
    for s in _kids(mesh, "source"):
        arr = next(iter(_kids(s, "float_array")), None)
        acc = s.find(".//{*}accessor")
        stride = int(acc.get("stride", "3")) if acc is not None else 3
        if arr is not None:
            sources[s.get("id")] = _floats(arr.text).reshape(-1, stride)[:, :3]
    verts = {}
    for v in _kids(mesh, "vertices"):
        for i in _kids(v, "input"):
            if i.get("semantic") == "POSITION":
                verts[v.get("id")] = sources[i.get("source").lstrip("#")]
    V, F = None, []
    for prim in mesh:
        kind = _tag(prim)
        if kind not in ("triangles", "polylist"):
            continue
        inputs = _kids(prim, "input")
        vin = next(i for i in inputs if i.get("semantic") == "VERTEX")
        pos = verts[vin.get("source").lstrip("#")]
        if V is not None and pos is not V:
            raise ValueError("a mesh whose primitives take different vertex arrays")
        V = pos
        stride = 1 + max(int(i.get("offset", "0")) for i in inputs)
        p = np.array("".join(c.text or "" for c in _kids(prim, "p")).split(), dtype=np.int64)
        idx = p.reshape(-1, stride)[:, int(vin.get("offset", "0"))]
        if kind == "triangles":
            F.append(idx.reshape(-1, 3))
            continue
        counts = np.array(_kids(prim, "vcount")[0].text.split(), dtype=np.int64)
        start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        for s, n in zip(start, counts):  # a polygon as a fan from its first corner
            F += [np.array([[idx[s], idx[s + k], idx[s + k + 1]] for k in range(1, n - 1)], dtype=np.int64)
                  .reshape(-1, 3)]
    if V is None:
        return None
    return V, np.concatenate(F) if F else np.zeros((0, 3), dtype=np.int64)


def _rotation(axis, degrees) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    t = np.radians(degrees)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def _local(node) -> np.ndarray:
    T = np.eye(4)
    for c in node:
        kind, M = _tag(c), np.eye(4)
        if kind == "matrix":
            M = _floats(c.text).reshape(4, 4)
        elif kind == "translate":
            M[:3, 3] = _floats(c.text)
        elif kind == "rotate":
            v = _floats(c.text)
            M[:3, :3] = _rotation(v[:3], v[3])
        elif kind == "scale":
            M[:3, :3] = np.diag(_floats(c.text))
        else:
            continue
        T = T @ M
    return T


_UP = {"Z_UP": np.eye(3), "Y_UP": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
       "X_UP": np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])}


def read_dae(path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) m, triangles (F, 3) vertex indices) of the COLLADA file ``path``.

    Raises
    ------
    ValueError, KeyError, OSError, ET.ParseError
        A file that is not readable COLLADA of this subset.
    """
    root = ET.parse(path).getroot()
    unit = root.find("{*}asset/{*}unit")
    up = root.find("{*}asset/{*}up_axis")
    world = np.eye(4)
    world[:3, :3] = _UP.get((up.text or "").strip() if up is not None else "Y_UP", np.eye(3))
    world[:3, :3] *= float(unit.get("meter", "1")) if unit is not None else 1.0
    geometries = {g.get("id"): g for g in root.iter() if _tag(g) == "geometry"}
    library = {n.get("id"): n for lib in root.iter() if _tag(lib) == "library_nodes" for n in _kids(lib, "node")}
    placed = []

    def walk(node, T):
        T = T @ _local(node)
        for c in node:
            kind = _tag(c)
            if kind == "instance_geometry":
                placed.append((geometries[c.get("url").lstrip("#")], T))
            elif kind == "instance_node" and c.get("url", "").lstrip("#") in library:
                walk(library[c.get("url").lstrip("#")], T)
            elif kind == "node":
                walk(c, T)

    inst = root.find("{*}scene/{*}instance_visual_scene")
    scenes = {s.get("id"): s for s in root.iter() if _tag(s) == "visual_scene"}
    scene = scenes.get(inst.get("url", "").lstrip("#")) if inst is not None else next(iter(scenes.values()), None)
    if scene is None:
        placed = [(g, np.eye(4)) for g in geometries.values()]
    else:
        for n in _kids(scene, "node"):
            walk(n, np.eye(4))
    Vs, Fs, n = [], [], 0
    for g, T in placed:
        m = _mesh(g)
        if m is None:
            continue
        V, F = m
        M = world @ T
        Vs.append(V @ M[:3, :3].T + M[:3, 3])
        Fs.append(F + n)
        n += len(V)
    if not Vs:
        raise ValueError(f"{path}: no triangles")
    return np.concatenate(Vs), np.concatenate(Fs)
