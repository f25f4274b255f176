"""Every cache lives in :mod:`ocp.core.caches`: bounded, keyed by content, emptied by one call."""
from __future__ import annotations

import ast
import importlib
import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ocp.core import caches
from ocp.arms import load_arm
from ocp.arms.bridge import build_functions
from ocp.core.profiles import Signal, Sine, Table
from ocp.spec import ArmSpec

ROOT = Path(__file__).resolve().parents[2] / "ocp"
MODELS = Path(__file__).resolve().parents[2] / "models"

# module-level state that is not a cache: registries (filled once, by name: the spaces, the
# objective terms, the solver adapters, the caches themselves), the open progress bars, the
# signals received
NOT_CACHES = {("core/space/base.py", "_REGISTRY"), ("methods/collocation/objectives.py", "TERMS"),
              ("methods/collocation/solvers/common.py", "ADAPTERS"), ("core/caches.py", "_ALL"),
              ("core/progress.py", "_open"), ("core/interrupts.py", "_received"), ("core/interrupts.py", "_held"),
              ("outputs/sweep/engines.py", "_SOLVED")}  # a count of variants per structure (bounded by the sweep)


@pytest.fixture(autouse=True)
def _empty():
    caches.clear()
    yield
    caches.clear()


def _write(path: Path, text: str, stamp: int | None = None) -> None:
    path.write_text(text)
    if stamp is not None:
        os.utime(path, ns=(stamp, stamp))


def test_a_cache_is_bounded_and_drops_the_least_recent():
    c = caches.Cache("test.bounded", 3)
    for k in range(10):
        c.put(k, k * k)
    assert len(c) == 3 and [c.get(k) for k in (7, 8, 9)] == [49, 64, 81]
    c.get(7)  # now the most recent: 8 goes first
    c.put(10, 100)
    assert 8 not in c and 7 in c and 10 in c
    assert c.stats() == {"hits": 4, "misses": 0, "size": 3, "max_size": 3}
    with pytest.raises(ValueError, match="size >= 1"):
        caches.Cache("test.empty", 0)


def test_a_cache_of_bytes_keeps_at_most_its_bytes_but_the_last_entry():
    c = caches.Cache("test.bytes", 100, max_bytes=2000, weigh=lambda v: v.nbytes)
    for k in range(5):
        c.put(k, np.zeros(100))  # 800 bytes each
    assert len(c) == 2
    c.put("big", np.zeros(1000))
    assert len(c) == 1 and "big" in c


def test_every_registered_cache_is_bounded():
    """Fill each cache of the package past its size: it keeps its size."""
    for module in ("outputs.animate.meshes", "arms.ik_qp", "methods.collocation.reuse", "results.nominal.meta", "spec",
                   "outputs.sweep.merit", "outputs.sweep.reuse"):
        importlib.import_module(f"ocp.{module}")  # each module registers its caches on import

    expected = {"animate.visuals", "arms.arms", "arms.ik_kits", "arms.ik_qp_tasks", "bridge.arm_functions",
                "collocation.interned_functions", "maps", "nominal.library_versions", "profiles.splines",
                "profiles.signal_functions", "profiles.signal_values", "spec.field_names", "sweep.builds",
                "sweep.transports"}
    assert expected <= set(caches.names())
    for name in caches.names():
        c = caches.cache(name, 1)  # the one registered (its own size)
        for k in range(c.size + 5):
            c.put(("filler", k), np.zeros(1))
        assert len(c) == c.size, name
    caches.clear()
    assert all(s["size"] == 0 and s["hits"] == s["misses"] == 0 for s in caches.stats().values())


def test_memoize_counts_hits_and_misses_and_clear_empties_it():
    calls = []

    @caches.memoize("test.square", 2)
    def square(x):
        calls.append(x)
        return x * x

    assert [square(3), square(3), square(4), square(5), square(3)] == [9, 9, 16, 25, 9]
    assert calls == [3, 4, 5, 3]  # 3 went first when 5 came
    assert caches.stats()["test.square"] == {"hits": 1, "misses": 4, "size": 2, "max_size": 2}
    caches.clear()
    assert len(square.cache) == 0
    square(4)
    assert calls[-1] == 4


def test_a_table_is_keyed_by_its_content_not_its_time_stamp(tmp_path):
    rows = "".join(f"{t},{v},0\n" for t, v in zip(range(5), (0, 1, 0, 1, 0)))
    _write(tmp_path / "tab.csv", "t,v,w\n" + rows, stamp=10**18)
    tab = Table(kind="table", file="tab.csv", column="v").bind(tmp_path)
    first = tab.spline
    os.utime(tmp_path / "tab.csv", ns=(2 * 10**18, 2 * 10**18))  # touched, unchanged
    assert tab.spline is first
    assert caches.stats()["profiles.splines"]["hits"] == 1
    # changed in place: the same size and time stamp
    changed = "t,v,w\n" + "".join(f"{t},{v},0\n" for t, v in zip(range(5), (0, 2, 0, 2, 0)))
    assert len(changed) == len("t,v,w\n" + rows)
    _write(tmp_path / "tab.csv", changed, stamp=2 * 10**18)
    again = tab.spline
    assert again is not first and again(1.0) == pytest.approx(2.0)


def test_a_urdf_is_keyed_by_its_content_not_its_time_stamp(tmp_path):
    text = (MODELS / "urdf" / "prismatic_1dof.urdf").read_text()
    urdf = tmp_path / "arm.urdf"
    _write(urdf, text, stamp=10**18)
    first = load_arm("p", ArmSpec(urdf="arm.urdf", frame="contact"), tmp_path)
    os.utime(urdf, ns=(2 * 10**18, 2 * 10**18))
    assert load_arm("p", ArmSpec(urdf="arm.urdf", frame="contact"), tmp_path) is first
    assert caches.stats()["bridge.arm_functions"]["hits"] >= 1
    # another joint limit of the same length, the time stamp restored
    changed = text.replace('upper="1.0"', 'upper="2.0"', 1)
    assert changed != text and len(changed) == len(text)
    _write(urdf, changed, stamp=2 * 10**18)
    second = load_arm("p", ArmSpec(urdf="arm.urdf", frame="contact"), tmp_path)
    assert second is not first
    assert second.position_upper[0] != first.position_upper[0]


def test_arm_functions_are_keyed_by_the_text_frame_and_gravity():
    text = (MODELS / "urdf" / "prismatic_1dof.urdf").read_text()
    a = build_functions(text, "contact")
    assert build_functions(str(text), "contact") is a
    assert build_functions(text, "contact", (0.0, 0.0, -1.0)) is not a


def test_signal_values_are_kept_by_value_and_cleared():
    t = np.linspace(0.0, 1.0, 11)
    a = Signal([Sine(kind="sine", amplitude=1.0, period=1.0)], 0.0, 1.0).evaluate(t)
    b = Signal([Sine(kind="sine", amplitude=1.0, period=1.0)], 0.0, 1.0).evaluate(t)  # an equal signal
    np.testing.assert_array_equal(a, b)
    assert caches.stats()["profiles.signal_values"]["hits"] == 1
    caches.clear()
    assert caches.stats()["profiles.signal_values"]["size"] == 0


def test_a_function_digest_is_its_content():
    x = ca.SX.sym("x")
    f, g, h = (ca.Function("f", [x], [e]) for e in (2 * x, 2 * x, 3 * x))
    assert caches.function_digest(f) == caches.function_digest(g) != caches.function_digest(h)


def test_kept_on_keeps_per_object_and_key_until_forgotten():
    class Holder:
        pass

    made = []
    a, b = Holder(), Holder()
    for obj, key in ((a, 1), (a, 1), (a, 2), (b, 1)):
        caches.kept_on(obj, "thing", key, lambda k=key: made.append(k) or k)
    assert made == [1, 2, 1]
    caches.forget(a, "thing")
    caches.kept_on(a, "thing", 1, lambda: made.append("again"))
    assert made[-1] == "again"


def _module_level_dicts(path: Path):
    """(name, line) of every module-level assignment of an empty dict/OrderedDict/list/set."""
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets, value = [node.target], node.value
        else:
            continue
        empty = isinstance(value, ast.Dict) and not value.keys
        if isinstance(value, ast.Call) and not value.args and not value.keywords:
            f = value.func
            empty = (f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")) in (
                "dict", "OrderedDict", "defaultdict", "WeakValueDictionary", "WeakKeyDictionary")
        if empty:
            for t in targets:
                yield ast.unparse(t), node.lineno


def test_no_module_level_cache_outside_the_caches_module():
    found = [f"{p.relative_to(ROOT)}:{line} {name}"
             for p in sorted(ROOT.rglob("*.py"))
             for name, line in _module_level_dicts(p)
             if (p.relative_to(ROOT).as_posix(), name) not in NOT_CACHES]
    assert not found, "module-level caches outside ocp/core/caches.py: " + ", ".join(found)
    # no setdefault-on-__dict__ cache and no functools cache either
    for p in ROOT.rglob("*.py"):
        if p.name == "caches.py":
            continue
        text = p.read_text()
        assert "__dict__.setdefault" not in text and "lru_cache" not in text, p


def test_the_scan_sees_a_cache(tmp_path):
    """The scan itself: a module-level dict is found (else the test above is vacuous)."""
    (tmp_path / "m.py").write_text("from collections import OrderedDict\n_C: dict = {}\n_D = OrderedDict()\nX = {1: 2}\n")
    assert [n for n, _ in _module_level_dicts(tmp_path / "m.py")] == ["_C", "_D"]
