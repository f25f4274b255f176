"""The object inside the contacts (:mod:`ocp.results.containment`): the distance of the MC from
the contacts' figure against hand computations, and the check in the nominal acceptance."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS, book_leader_data

from ocp.results.containment import MARGIN, containment, distance_outside
from ocp.spec import parse


def test_distance_on_a_line_is_the_gap_to_the_interval():
    assert distance_outside([0.2], [[0.15], [0.25]]) == 0.0
    assert distance_outside([0.31], [[0.15], [0.25]]) == pytest.approx(0.06, abs=1e-15)
    assert distance_outside([0.10], [[0.25], [0.15]]) == pytest.approx(0.05, abs=1e-15)


def test_planar_segment_projects_the_mc_onto_the_contacts_line():
    # contacts (0, 1) and (2, 1): the MC at (3, 0) projects to (3, 1), 1 m past the end (2, 1)
    assert distance_outside([3.0, 0.0], [[0.0, 1.0], [2.0, 1.0]]) == pytest.approx(1.0, abs=1e-12)
    assert distance_outside([1.0, -5.0], [[0.0, 1.0], [2.0, 1.0]]) == 0.0


def test_planar_triangle_distance_to_the_nearest_edge():
    tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    assert distance_outside([0.2, 0.2], tri) == 0.0
    # (1, 1): nearest point of the hypotenuse x + z = 1 is (0.5, 0.5), distance √0.5
    assert distance_outside([1.0, 1.0], tri) == pytest.approx(np.sqrt(0.5), abs=1e-12)
    # (-1, -1): the nearest point is the vertex (0, 0)
    assert distance_outside([-1.0, -1.0], tri) == pytest.approx(np.sqrt(2.0), abs=1e-12)


def test_spatial_triangle_measures_in_its_plane():
    tri = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]
    # above the triangle's interior: the plane offset is not counted
    assert distance_outside([0.2, 0.2, 0.0], tri) == 0.0
    # its foot (2, 0, 1) is 1 m past the vertex (1, 0, 1)
    assert distance_outside([2.0, 0.0, 5.0], tri) == pytest.approx(1.0, abs=1e-12)


def test_spatial_tetrahedron_distance_to_a_facet():
    tet = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    assert distance_outside([0.1, 0.1, 0.1], tet) == 0.0
    # (1, 1, 1): the facet x + y + z = 1 is at distance (3 − 1)/√3 and its foot (1/3, 1/3, 1/3) is inside it
    assert distance_outside([1.0, 1.0, 1.0], tet) == pytest.approx(2.0 / np.sqrt(3.0), abs=1e-12)
    assert distance_outside([0.0, 0.0, -0.5], tet) == pytest.approx(0.5, abs=1e-12)


def test_containment_finds_the_worst_sample():
    t = np.array([0.0, 1.0, 2.0])
    found = containment(t, [[0.2], [0.27], [0.24]], [[[0.15]] * 3, [[0.25], [0.25], [0.25]]])
    assert found["outside"] == pytest.approx(0.02, abs=1e-15) and found["t"] == 1.0
    assert found["figure"] == "interval"


def _solve(data):
    from ocp.pipeline import solve

    for c in data["contacts"]:
        c.pop("arm")
    return solve(parse(data, base_dir=MODELS), method="book", joints=False)


def test_leader_conditions_inside_the_contacts_pass():
    nom = _solve(book_leader_data(dt=0.01))
    z1, z0, z3 = nom["Y.arm1.z"], nom["Y.object.z"], nom["Y.arm2.z"]
    hand = np.maximum.reduce([z1 - z0, z0 - z3, np.zeros_like(z0)]).max()
    assert hand == 0.0 and nom.meta.residuals["containment_outside"] == 0.0
    assert nom.meta.status.value == "solved"
    assert not [m for m in nom.meta.messages if m.startswith("containment:")]


def test_leader_conditions_object_outside_the_contacts_is_inaccurate():
    """The object's unloaded MC 0.05 m above arm2 (both offsets below it): outside the segment."""
    data = book_leader_data(dt=0.01)
    data["object"]["pose"] = [0.30]
    data["elastic"]["connections"][0]["offset"] = -0.15
    data["elastic"]["connections"][1]["offset"] = -0.05
    nom = _solve(data)
    z1, z0, z3 = nom["Y.arm1.z"], nom["Y.object.z"], nom["Y.arm2.z"]
    hand = float(np.max(z0 - np.maximum(z1, z3)))  # the MC above both contacts
    assert hand > 0.04
    assert nom.meta.residuals["containment_outside"] == pytest.approx(hand, abs=1e-12)
    assert nom.meta.status.value == "inaccurate"
    note = [m for m in nom.meta.messages if m.startswith("containment:")]
    assert len(note) == 1 and "'object'" in note[0] and "outside the interval" in note[0]
    assert f"{hand:.3g} m" in note[0] and f"margin {MARGIN:.3g} m" in note[0]
