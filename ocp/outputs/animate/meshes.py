"""An arm's visual meshes for the 3-D view: loaded by Pinocchio, decimated, as triangle arrays.

The URDF's ``<visual>`` elements are read by Pinocchio (``buildGeomFromUrdfString``, meshes
through coal and assimp: STL, DAE, OBJ), so no mesh parser is added.  Each geometry becomes an
indexed triangle array, vertices in its geometry frame (the URDF's mesh scale applied) and
faces as vertex indices; boxes, cylinders and spheres are tessellated here (and a COLLADA file
whose triangles coal mis-indexes is read by :mod:`ocp.outputs.animate.collada`).  The page embeds
them once per URDF and poses them per sample (:class:`~ocp.outputs.animate.chain.Chain`), so an arm
model's triangles are capped (:data:`TRIANGLE_BUDGET`) to keep the HTML small: a mesh above
its share is decimated by vertex clustering (cells of a uniform grid merged into their mean
vertex, degenerate and repeated triangles dropped; Rossignac and Borrel, 1993), which keeps
the outline to within a cell.
"""
from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ocp.core import caches

__all__ = ["TRIANGLE_BUDGET", "ArmMeshes", "load_visual", "decimate_mesh", "package_dirs"]

#: Triangles embedded per arm model (URDF), over all its meshes.
TRIANGLE_BUDGET = 20_000


@dataclasses.dataclass(frozen=True)
class ArmMeshes:
    """The drawn meshes of one arm model.

    Attributes
    ----------
    key : str
        Names the model (its URDF file): arms of one model share the embedded meshes.
    geometry : pinocchio.GeometryModel
        The visual geometry objects that are drawn, in this order.
    vertices : tuple of numpy.ndarray, shape (V, 3), float32
        Per geometry, its vertices (m) in its geometry frame.
    faces : tuple of numpy.ndarray, shape (F, 3), uint32
        Per geometry, its triangles (counter-clockwise seen from outside, as loaded).
    source_triangles : tuple of int
        Per geometry, its triangle count before decimation.
    """

    key: str
    geometry: object
    vertices: tuple
    faces: tuple
    source_triangles: tuple


def package_dirs(urdf_path, share=None) -> list[str]:
    """Folders where ``package://NAME/...`` meshes of ``urdf_path`` are looked for.

    Pinocchio takes ``DIR/NAME/...`` for each folder DIR given.  Without a robot set's
    ``share`` folder, the URDF's own folder and every folder above it are given: a URDF inside
    its package tree (``.../NAME/urdf/x.urdf``) then finds its meshes wherever the tree lies.
    """
    folder = Path(urdf_path).resolve().parent
    dirs = [str(share)] if share is not None else []
    return dirs + [str(p) for p in (folder, *folder.parents)]


def _triangles(obj) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices, faces) of a Pinocchio geometry object, or None for a kind that is not drawn."""
    geom = obj.geometry
    kind = type(geom).__name__
    if kind.startswith("BVHModel"):
        V = np.asarray(geom.vertices(), dtype=float).reshape(-1, 3)
        F = np.empty((geom.num_tris, 3), dtype=np.int64)
        for i in range(geom.num_tris):
            t = geom.tri_indices(i)
            F[i] = (t[0], t[1], t[2])
        if len(np.unique(F)) < len(V) and str(obj.meshPath).lower().endswith(".dae"):
            # coal's triangles of a multi-material COLLADA node miss their offset (collada.py)
            from ocp.outputs.animate.collada import read_dae

            try:
                V, F = read_dae(obj.meshPath)
            except (ValueError, KeyError, IndexError, OSError, ET.ParseError):
                pass  # coal's mesh then, with its stray triangles
            else:
                V = V * np.asarray(obj.meshScale, dtype=float)
        return V, F
    if kind == "Box":
        h = np.asarray(geom.halfSide, dtype=float)
        V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * h
        F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
        return V, F
    if kind in ("Cylinder", "Sphere"):
        n = 24
        a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        if kind == "Cylinder":
            r, h = float(geom.radius), float(geom.halfLength)
            rings = [(r, -h), (r, h)]
        else:
            r = float(geom.radius)
            rings = [(r * np.sin(p), -r * np.cos(p)) for p in np.linspace(0, np.pi, 13)[1:-1]]
        V = [[0.0, 0.0, rings[0][1] if kind == "Cylinder" else -r]]
        V += [[rr * np.cos(t), rr * np.sin(t), z] for rr, z in rings for t in a]
        V += [[0.0, 0.0, rings[-1][1] if kind == "Cylinder" else r]]
        top, F = len(V) - 1, []
        for i in range(n):
            j = (i + 1) % n
            F.append([0, 1 + j, 1 + i])
            F.append([top, 1 + (len(rings) - 1) * n + i, 1 + (len(rings) - 1) * n + j])
            for k in range(len(rings) - 1):
                lo, hi = 1 + k * n, 1 + (k + 1) * n
                F += [[lo + i, lo + j, hi + j], [lo + i, hi + j, hi + i]]
        return np.array(V), np.array(F)
    return None


def _cluster(V: np.ndarray, F: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices merged per grid cell of side ``cell`` (their mean), with the surviving faces."""
    ijk = np.floor((V - V.min(axis=0)) / cell).astype(np.int64)
    n = int(ijk.max()) + 1
    _, inv = np.unique((ijk[:, 0] * n + ijk[:, 1]) * n + ijk[:, 2], return_inverse=True)
    inv = inv.reshape(-1)
    count = np.bincount(inv).astype(float)
    W = np.column_stack([np.bincount(inv, weights=V[:, d]) for d in range(3)]) / count[:, None]
    G = inv[F]
    G = G[(G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 0] != G[:, 2])]
    if len(G):  # a triangle once, whichever its corners' order
        m = len(W)
        S = np.sort(G, axis=1)
        _, first = np.unique((S[:, 0] * m + S[:, 1]) * m + S[:, 2], return_index=True)
        G = G[np.sort(first)]
    return W, G


def _compact(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used, inv = np.unique(F.reshape(-1), return_inverse=True)
    return V[used], inv.reshape(-1, 3)


def decimate_mesh(V: np.ndarray, F: np.ndarray, budget: int) -> tuple[np.ndarray, np.ndarray]:
    """The mesh (V, F) with at most ``budget`` triangles, by vertex clustering.

    The finest grid (cells per side of the bounding box, found by bisection) whose clustered
    mesh fits is kept; a mesh within the budget keeps its triangles (coincident vertices merged,
    unused ones dropped).
    """
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if len(F):  # one vertex per position (an STL repeats a vertex in each of its triangles)
        V, weld = np.unique(np.asarray(V, dtype=float), axis=0, return_inverse=True)
        F = weld.reshape(-1)[F]
    if len(F) <= budget:
        return _compact(V, F) if len(F) else (V[:0], F)
    span = float(np.max(V.max(axis=0) - V.min(axis=0)))
    if budget <= 0 or span <= 0:
        return V[:0], F[:0]
    lo, hi = 1, 4096  # cells per side: lo fits (one cell leaves no triangle), hi is tried
    best = _cluster(V, F, span * (1 + 1e-9))
    while hi - lo > 1:
        mid = (lo + hi) // 2
        W, G = _cluster(V, F, span / mid)
        if len(G) <= budget:
            lo, best = mid, (W, G)
        else:
            hi = mid
    return _compact(*best) if len(best[1]) else (V[:0], F[:0])


def _shares(sizes: list[int], budget: int) -> list[int]:
    """Triangles allowed per mesh: the budget shared evenly, a small mesh's slack to the others."""
    out, left = [0] * len(sizes), budget
    order = sorted(range(len(sizes)), key=lambda i: sizes[i])
    for n, i in enumerate(order):
        out[i] = min(sizes[i], left // (len(sizes) - n))
        left -= out[i]
    return out


_VISUALS = caches.cache("animate.visuals", 16)  # (key, SHA-256 of the URDF, folders, budget) -> ArmMeshes


def load_visual(pin, model, urdf_text: str, key: str, dirs: list[str],
                budget: int = TRIANGLE_BUDGET) -> ArmMeshes | None:
    """The visual meshes of the URDF ``urdf_text`` (of ``model``), or None if it has none.

    Parameters
    ----------
    pin : module
        ``pinocchio``.
    model : pinocchio.Model
        Built from ``urdf_text``.
    key : str
        Names the model (the URDF's path); the result is cached by key, text and folders.
    dirs : list of str
        Package folders (:func:`package_dirs`).
    budget : int, optional
        Triangles over all the model's meshes.

    Raises
    ------
    ValueError, RuntimeError
        As Pinocchio, when a mesh file is not found or cannot be read.
    """
    ck = (key, caches.text_digest(urdf_text), tuple(dirs), budget)
    hit = _VISUALS.get(ck, _VISUALS)  # the cache itself: not there (None is a value: no meshes)
    if hit is not _VISUALS:
        return hit
    full = pin.buildGeomFromUrdfString(model, urdf_text, pin.GeometryType.VISUAL, package_dirs=dirs)
    kept, meshes = pin.GeometryModel(), []
    for obj in full.geometryObjects:
        tri = _triangles(obj)
        if tri is not None and len(tri[1]):
            kept.addGeometryObject(obj)
            meshes.append(tri)
    visual = None
    if meshes:
        shares = _shares([len(F) for _, F in meshes], budget)
        small = [decimate_mesh(V, F, s) for (V, F), s in zip(meshes, shares)]
        visual = ArmMeshes(key=key, geometry=kept,
                        vertices=tuple(np.ascontiguousarray(V, dtype="<f4") for V, _ in small),
                        faces=tuple(np.ascontiguousarray(F, dtype="<u4") for _, F in small),
                        source_triangles=tuple(len(F) for _, F in meshes))
    _VISUALS.put(ck, visual)
    return visual
