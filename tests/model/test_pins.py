"""Which rows of a phase are equations (ocp.model.pins), on the book example's line
(stacked rows: 0 arm1 = the leader, 1 arm2 = the follower, 2 the object)."""
import casadi as ca
import numpy as np

from closed_forms import MODELS
from conftest import book_leader_data, spec_data
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec import parse

def _num(x) -> np.ndarray:
    """The numbers of a constant CasADi expression."""
    return np.asarray(ca.evalf(ca.SX(x))).ravel()


POS = {"z": {"kind": "linear", "start": 0.25, "end": 0.24}}


def _task(data) -> Task:
    for c in data["contacts"]:
        c.pop("arm", None)
    return Task(system_of(parse(data, MODELS)))


def test_plain_phases_are_the_newton_rows():
    rows = _task(spec_data("book_linear")).rows_of[0]
    assert rows.plain and rows.slots == (("R", 1), ("R", 2))


def test_a_positioned_follower_trades_its_row_for_its_pin_and_gets_its_force_from_the_row():
    d = spec_data("book_linear")
    d["phases"][0].update(forces={}, positions={"arm2": POS})
    task = _task(d)
    rows = task.rows_of[0]
    assert rows.slots == (("E", 1), ("R", 2)) and rows.pinned == (1,) and rows.forced == (1,)
    R, E = ca.DM([10.0, -7.0, 3.0]), ca.DM([0.0, 0.5, 0.0])
    assert np.allclose(_num(rows.equations(R, E)), [0.5, 3.0])
    # the follower's force is its row, the leader's its own
    assert np.allclose(_num(task.contact_forces(0, R, ca.DM([0.0]))), [10.0, -7.0])
    assert abs(_num(task.targets(0, ca.DM(0.5), 0))[1] - 0.245) < 1e-15
    assert abs(_num(task.targets(0, ca.DM(0.5), 1))[1] + 0.01) < 1e-15  # its rate, m/s


def test_on_a_support_the_object_row_goes_to_the_leader_or_the_held_object():
    d = spec_data("book_linear")
    d["object"]["support"] = True
    d["phases"][0].update(forces={"arm2": {"z": -20.0}}, positions={"arm1": {"z": 0.15}})
    rows = _task(d).rows_of[0]
    assert rows.supported and rows.slots == (("R", 1), ("E", 0)) and rows.forced == ()
    d = book_leader_data()
    d["object"]["support"] = True
    rows = _task(d).rows_of[0]
    assert rows.slots == (("R", 1), ("E", 2)) and rows.held == {2: 0.2}
    d = spec_data("book_linear")
    d["object"]["support"] = True
    d["phases"][0]["forces"]["arm1"] = {"z": 100.0}
    rows = _task(d).rows_of[0]
    assert rows.leader_forced and rows.slots == (("R", 1), ("L", 0))
    assert np.allclose(_num(rows.equations(ca.DM([130.0, 1.0, 2.0]), None, ca.DM([100.0]))), [1.0, 30.0])
