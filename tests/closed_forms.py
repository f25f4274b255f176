"""Closed-form nominals of the shipped examples (docs/examples.md, 'Book example' and 'Planar example'), written out by hand.

These are the independent references the tests compare every method against.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

MODELS = Path(__file__).resolve().parents[1] / "models"

# book example, section 4
M, CP, CK, DP, DK, S1, S3, G = 25.0, 20e3, 10e3, 500.0, 1000.0, 0.05, 0.05, 9.81
M1 = M2 = 12.5
CF = np.log(-100.0 / -20.0 - 1.0) / 1.0


def septic(tau):
    return tau**4 * (35 - 84 * tau + 70 * tau**2 - 20 * tau**3)


def dseptic(tau):
    return 140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6


def d2septic(tau):
    return 420 * tau**2 - 1680 * tau**3 + 2100 * tau**4 - 840 * tau**5


def book_object(t):
    """Y2, dY2, ddY2 of the book example."""
    t = np.asarray(t, dtype=float)
    tau = np.clip(t - 1.0, 0.0, 1.0)
    w = 2 * np.pi / 1.0
    lift = (0.2 + 0.1 * septic(tau), 0.1 * dseptic(tau), 0.1 * d2septic(tau))
    sine = (0.3 + 0.02 * np.sin(w * (t - 2)), 0.02 * w * np.cos(w * (t - 2)), -0.02 * w**2 * np.sin(w * (t - 2)))
    out = []
    for k in range(3):
        hold = np.full_like(t, 0.2 if k == 0 else 0.0)
        out.append(np.where(t <= 1.0, hold, np.where(t <= 2.0, lift[k], sine[k])))
    return out


def book_follower_force(t):
    t = np.asarray(t, dtype=float)
    return np.where(t <= 1.0, -20.0 * (1 + np.exp(CF * t)),
                    np.where(t <= 2.0, -100.0, -100.0 + 10.0 * np.sin(2 * np.pi * (t - 2) / 0.5)))


def book_undamped(t):
    """Y1, Y2, Y3, F1, F2 of the undamped book example (everything algebraic)."""
    Y2, _, a2 = book_object(t)
    F2 = book_follower_force(t)
    F1 = M * (a2 + G) - F2
    return Y2 - S1 + F1 / CP, Y2, Y2 + S3 + F2 / CK, F1, F2


# planar example, section 4b
PM, PI = 10.0, 0.2
P0 = np.array([0.5, 0.4, 0.0])
RHO = {"arm1": np.array([-0.15, 0.0]), "arm2": np.array([0.15, 0.0])}
C = {"arm1": np.array([20e3, 20e3, 200.0]), "arm2": np.array([15e3, 15e3, 150.0])}
GVEC = np.array([0.0, -9.81])


def rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s], [-s, c]])


def cross(r, f):
    """Planar moment about +y of force f at offset r: r_z f_x − r_x f_z."""
    return r[1] * f[0] - r[0] * f[1]


def planar_object(t):
    t = np.asarray(t, dtype=float)
    end = np.array([0.6, 0.55, 0.4])
    tau = np.clip((t - 1.0) / 2.0, 0.0, 1.0)
    pos = P0[None, :] + (end - P0)[None, :] * septic(tau)[:, None]
    acc = (end - P0)[None, :] * d2septic(tau)[:, None] / 4.0
    return pos, acc


def planar_follower_force(t):
    """arm2's force in the object frame (x, z, moment)."""
    t = np.asarray(t, dtype=float)
    fx = np.where(t <= 1.0, -10.0 + (-50.0) * septic(np.clip(t, 0, 1)), -60.0)
    return np.stack([fx, np.full_like(t, 49.05), np.zeros_like(t)], axis=1)


def planar(t):
    """Closed form of the planar example: poses (x, z, θ) and world forces (x, z, M) of both arms."""
    pose0, acc0 = planar_object(t)
    w2 = planar_follower_force(t)
    out = {"arm1": ([], []), "arm2": ([], [])}
    for k in range(len(t)):
        p0, th0 = pose0[k, :2], pose0[k, 2]
        R0 = rot(th0)
        d2 = w2[k] / C["arm2"]
        p2 = p0 + R0 @ (RHO["arm2"] + d2[:2])
        f2 = R0 @ w2[k, :2]
        f1 = PM * (acc0[k, :2] - GVEC) - f2
        d1 = np.r_[R0.T @ f1 / C["arm1"][:2], 0.0]
        p1 = p0 + R0 @ (RHO["arm1"] + d1[:2])
        M1 = PI * acc0[k, 2] - w2[k, 2] - cross(p2 - p0, f2) - cross(p1 - p0, f1)
        d1[2] = M1 / C["arm1"][2]
        out["arm1"][0].append([p1[0], p1[1], th0 + d1[2]])
        out["arm1"][1].append([f1[0], f1[1], M1])
        out["arm2"][0].append([p2[0], p2[1], th0 + d2[2]])
        out["arm2"][1].append([f2[0], f2[1], w2[k, 2]])
    return {k: (np.array(v[0]), np.array(v[1])) for k, v in out.items()}


def away_from_boundaries(t, boundaries, width):
    t = np.asarray(t)
    mask = np.ones(t.shape, dtype=bool)
    for b in boundaries:
        mask &= np.abs(t - b) > width
    return mask
