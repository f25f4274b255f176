"""The object inside the contacts: "the object must remain within the geometric figure
determined by the contact points" (the book's condition on leader-driven motion).

Under leader conditions the object's displacement is free: nothing in the equations keeps its
mass centre (MC) between the grippers.  This module measures, at every sample, how far the MC is
outside the figure of the contact points, by one rule in every space:

1. the figure is the convex hull of the contact positions (a segment for m = 2 contacts, a
   triangle for 3 in space, a polygon or polytope for more);
2. the MC is projected orthogonally onto the figure's own affine hull (the line through two
   contacts, the plane of three; nothing is projected when the hull spans the space), so that a
   grip whose contacts lie off the MC's level (a box held at its sides above its MC) is not
   called "outside" for that offset;
3. the distance is that of the projected MC from the figure (0 inside): from the segment, from
   the polygon's edges (planar hull, or a spatial triangle in its plane), or from the polytope's
   triangular facets (spatial, m ≥ 4, full-dimensional; :class:`scipy.spatial.ConvexHull`).

In ``line`` the figure is the interval of the contacts' z.  A distance beyond :data:`MARGIN`
makes a solved nominal ``inaccurate`` (:func:`ocp.results.acceptance.checked`), with a message
naming the time and the distance; ``containment_outside`` (m) is recorded in its residuals.
"""
from __future__ import annotations

import numpy as np

#: Largest distance (m) of the object's MC outside the contacts' figure that still passes.
MARGIN = 1e-6
#: Relative size below which a direction of the contacts' spread counts as degenerate.
_RANK_TOL = 1e-9


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance of ``p`` from the segment ``a``–``b`` (any dimension)."""
    d = b - a
    dd = float(d @ d)
    s = 0.0 if dd == 0.0 else min(1.0, max(0.0, float((p - a) @ d) / dd))
    return float(np.linalg.norm(p - a - s * d))


def _triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Distance of ``p`` from the triangle ``a b c`` in 3-D (its plane region, then its edges)."""
    n = np.cross(b - a, c - a)
    nn = float(n @ n)
    if nn > 0.0:
        q = p - float((p - a) @ n) / nn * n  # the foot in the triangle's plane
        inside = all(float(np.cross(v1 - v0, q - v0) @ n) >= 0.0 for v0, v1 in ((a, b), (b, c), (c, a)))
        if inside:
            return float(np.linalg.norm(p - q))
    return min(_segment_distance(p, u, v) for u, v in ((a, b), (b, c), (c, a)))


def distance_outside(mc, contacts) -> float:
    """How far (m) the point ``mc`` is outside the figure of the points ``contacts`` (module rule).

    Parameters
    ----------
    mc : (d,) array
        The object's MC position (d = 1, 2 or 3).
    contacts : (m, d) array
        The contact positions, m ≥ 2.
    """
    p = np.asarray(mc, dtype=float).reshape(-1)
    C = np.asarray(contacts, dtype=float).reshape(-1, p.size)
    centre = C.mean(axis=0)
    _, s, Vt = np.linalg.svd(C - centre, full_matrices=False)
    scale = max(float(s.max(initial=0.0)), 1e-300)
    basis = Vt[s > _RANK_TOL * scale]  # (r, d): the figure's own directions
    r = basis.shape[0]
    if r == 0:  # all contacts at one point: the distance from it
        return float(np.linalg.norm(p - centre))
    u, U = basis @ (p - centre), (C - centre) @ basis.T  # the projected MC, the figure, in r coordinates
    if r == 1:
        lo, hi = float(U.min()), float(U.max())
        return max(lo - float(u[0]), float(u[0]) - hi, 0.0)
    from scipy.spatial import ConvexHull

    hull = ConvexHull(U)
    if np.all(hull.equations[:, :-1] @ u + hull.equations[:, -1] <= 1e-12 * scale):
        return 0.0
    if r == 2:
        return min(_segment_distance(u, U[i], U[j]) for i, j in hull.simplices)
    return min(_triangle_distance(u, *U[f]) for f in hull.simplices)


def containment(t, mc, contacts) -> dict:
    """The largest distance of the MC outside the contacts' figure over a trajectory.

    Parameters
    ----------
    t : (N,) array
        Times, s.
    mc : (N, d) array
        The object's MC positions.
    contacts : sequence of (N, d) arrays
        Each contact's positions.

    Returns
    -------
    dict
        ``outside`` (m, the largest distance), ``t`` (s, where it is) and ``figure`` (what the
        contacts span: "interval", "segment", "polygon", "triangle" or "polytope").
    """
    mc = np.atleast_2d(np.asarray(mc, dtype=float).reshape(len(t), -1))
    stack = np.stack([np.asarray(c, dtype=float).reshape(len(t), -1) for c in contacts], axis=1)  # (N, m, d)
    dist = np.array([distance_outside(mc[k], stack[k]) for k in range(len(t))])
    k = int(np.argmax(dist))
    m, d = stack.shape[1], stack.shape[2]
    figure = ("interval" if d == 1 else "segment" if m == 2 else
              "triangle" if m == 3 and d == 3 else "polygon" if d == 2 or m == 3 else "polytope")
    return {"outside": float(dist[k]), "t": float(np.asarray(t, float)[k]), "figure": figure}


def message(found: dict, obj: str, margin: float = MARGIN) -> str | None:
    """The named message of a :func:`containment` result beyond ``margin``, else None."""
    if found["outside"] <= margin:
        return None
    return (f"containment: the object {obj!r}'s MC is {found['outside']:.3g} m outside the {found['figure']} of "
            f"the contact points at t = {found['t']:.4g} s (margin {margin:.3g} m; the object must remain "
            "within the figure the contacts determine)")
