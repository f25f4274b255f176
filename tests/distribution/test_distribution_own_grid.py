"""The pan-limited showcase on its own 0.004 s grid (a file of its own, so that this slow test and
the 0.02 s acceptance in test_distribution.py run on different workers)."""
from __future__ import annotations

import numpy as np
import pytest
from test_distribution import _acceptance


@pytest.mark.slow
def test_the_second_stage_meets_the_limit_smoothly_on_the_showcase_grid():
    """The pan-limited showcase on its own 0.004 s grid (the transport phase's 751 samples in one
    whole-horizon QP): the acceptance as at 0.02 s, and where the per-sample forces chattered (issue
    25: at t = 3.036 s the pan torque went 11.13 → 9.96 → 11.07 → 11.13 N·m within 12 ms, ddY.ur5.rz
    −2.14 rad/s² at one sample between −0.09 and −0.31) the pan torque's second differences stay
    within 10x the coordinated nominal's largest, and the node's within 1 % of its range over the
    transport (measured 1.1e-3 rad/s², 2000x below that jump; the coordinated node, turning with
    the box alone, bends 13x less)."""
    _, _, nom, ref = _acceptance(0.004)
    near = (nom.t > 3.0) & (nom.t < 3.08)
    moving = nom.t > 1.0
    pan = "tau.ur5.shoulder_pan_joint"
    assert np.abs(np.diff(nom.columns[pan][near], 2)).max() <= 10 * np.abs(np.diff(ref.columns[pan][moving], 2)).max()
    rz = nom.columns["ddY.ur5.rz"]
    assert np.abs(np.diff(rz[near], 2)).max() <= 1e-2 * np.ptp(rz[moving])
