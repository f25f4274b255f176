"""A corpus of hostile specs: each is refused at load, with the YAML path named, no traceback.

Every case is built from the book example (``models/book_linear.yaml``) by one change and
checked in-process through ``ocp.spec.load`` (the SpecError's ``path`` is compared exactly, and
its time and memory are bounded); one case per class also goes through the real command line,
``python -m ocp validate``, in a subprocess with an address-space limit and a timeout.  A
last group checks that no spec can make a solver load a library or write a file.
"""
from __future__ import annotations

import copy
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from ocp.errors import SpecError
from ocp.spec import load
from ocp.core.yamlio import load_file

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
URDF = MODELS / "urdf" / "prismatic_1dof.urdf"


def _base() -> dict:
    data = load_file(MODELS / "book_linear.yaml")
    for c in data["contacts"]:
        c["arm"]["urdf"] = str(URDF)
    return data


BASE = _base()


def _set(path: str, value):
    """A change: set the dotted/indexed ``path`` of the book example to ``value``."""
    def change(d):
        keys = path.replace("[", ".[").split(".")
        node = d
        for k in keys[:-1]:
            node = node[int(k[1:-1])] if k.startswith("[") else node.setdefault(k, {})
        last = keys[-1]
        if last.startswith("["):
            node[int(last[1:-1])] = value
        else:
            node[last] = value
    return change


def _del(path: str):
    def change(d):
        *head, last = path.split(".")
        node = d
        for k in head:
            node = node[int(k)] if k.isdigit() else node[k]
        del node[last]
    return change


def _both(*changes):
    def change(d):
        for c in changes:
            c(d)
    return change


def _col(**entries):
    """Changes of the collocation: section."""
    return _both(*[_set(f"collocation.{k}", v) for k, v in entries.items()])


def _opts(solver="ipopt", **options):
    return _col(solver=solver, solver_options={k.replace("__", "."): v for k, v in options.items()})


def _text(text: str):
    """A case given as YAML text (or bytes), written as it is."""
    return text


def _book_text() -> str:
    return yaml.safe_dump(BASE, sort_keys=False)


def _fifo(tmp: Path) -> str:
    p = tmp / "fifo.urdf"
    if not p.exists():
        os.mkfifo(p)
    return str(p)


def _sparse(tmp: Path, name: str, size: int) -> str:
    p = tmp / name
    with open(p, "wb") as fh:
        fh.truncate(size)
    return str(p)


def _bad_joint_urdf(tmp: Path) -> str:
    p = tmp / "bad_joint.urdf"
    p.write_text(URDF.read_text().replace('name="slide"', 'name="slide.1"'))
    return str(p)


def _table(tmp: Path, content: bytes | None = None) -> str:
    p = tmp / "table.csv"
    p.write_bytes(content if content is not None else b"t,z\n0,0.2\n1,0.2\n2,0.2\n3,0.2\n4,0.2\n")
    return str(p)


def _urdf(where):
    """Both arms' URDF set by ``where(tmp)`` (a path)."""
    return lambda tmp: _both(_set("contacts[0].arm.urdf", where(tmp)), _set("contacts[1].arm.urdf", where(tmp)))


def _table_case(where):
    return lambda tmp: _set("phases[2].forces.arm2.z", {"kind": "table", "file": where(tmp), "column": "z"})


DEEP_FLOW = "name: x\ndescription: " + "[" * 100_000 + "]" * 100_000 + "\n"
DEEP_MAP = "name: x\nobject: " + "{a: " * 100_000 + "1" + "}" * 100_000 + "\n"
LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))

# (id, change or text or callable(tmp) -> change, expected SpecError.path)
CASES = [
    # ----------------------------------------------------------- solver options
    ("ipopt_hsllib", _opts(ipopt__hsllib="/tmp/evil.so"), "collocation.solver_options.ipopt.hsllib"),
    ("ipopt_pardisolib", _opts(ipopt__pardisolib="evil.so"), "collocation.solver_options.ipopt.pardisolib"),
    ("ipopt_output_file", _opts(ipopt__output_file="/tmp/x.txt"), "collocation.solver_options.ipopt.output_file"),
    ("ipopt_option_file_name", _opts(ipopt__option_file_name="ipopt.opt"), "collocation.solver_options.ipopt.option_file_name"),
    ("ipopt_file_print_level", _opts(ipopt__file_print_level=5), "collocation.solver_options.ipopt.file_print_level"),
    ("ipopt_linear_solver_ma27", _opts(ipopt__linear_solver="ma27"), "collocation.solver_options.ipopt.linear_solver"),
    ("ipopt_linear_solver_spral", _opts(ipopt__linear_solver="spral"), "collocation.solver_options.ipopt.linear_solver"),
    ("ipopt_mc19", _opts(ipopt__linear_system_scaling="mc19"), "collocation.solver_options.ipopt.linear_system_scaling"),
    ("ipopt_print_level_13", _opts(ipopt__print_level=13), "collocation.solver_options.ipopt.print_level"),
    ("ipopt_print_level_float", _opts(ipopt__print_level=2.5), "collocation.solver_options.ipopt.print_level"),
    ("ipopt_print_level_bool", _opts(ipopt__print_level=True), "collocation.solver_options.ipopt.print_level"),
    ("ipopt_tol_negative", _opts(ipopt__tol=-1.0), "collocation.solver_options.ipopt.tol"),
    ("ipopt_tol_zero", _opts(ipopt__tol=0.0), "collocation.solver_options.ipopt.tol"),
    ("ipopt_tol_string", _opts(ipopt__tol="small"), "collocation.solver_options.ipopt.tol"),
    ("ipopt_max_iter_negative", _opts(ipopt__max_iter=-1), "collocation.solver_options.ipopt.max_iter"),
    ("ipopt_max_iter_float", _opts(ipopt__max_iter=1.5), "collocation.solver_options.ipopt.max_iter"),
    ("ipopt_mu_strategy_value", _opts(ipopt__mu_strategy="fast"), "collocation.solver_options.ipopt.mu_strategy"),
    ("ipopt_hessian_value", _opts(ipopt__hessian_approximation="bfgs"), "collocation.solver_options.ipopt.hessian_approximation"),
    ("ipopt_pivot_order_8", _opts(ipopt__mumps_pivot_order=8), "collocation.solver_options.ipopt.mumps_pivot_order"),
    ("ipopt_mumps_scaling_78", _opts(ipopt__mumps_scaling=78), "collocation.solver_options.ipopt.mumps_scaling"),
    ("ipopt_pivtol_2", _opts(ipopt__mumps_pivtol=2.0), "collocation.solver_options.ipopt.mumps_pivtol"),
    ("ipopt_bound_frac_1", _opts(ipopt__bound_frac=1.0), "collocation.solver_options.ipopt.bound_frac"),
    ("ipopt_history_huge", _opts(ipopt__limited_memory_max_history=10**9), "collocation.solver_options.ipopt.limited_memory_max_history"),
    ("ipopt_mumps_mem_huge", _opts(ipopt__mumps_mem_percent=10**9), "collocation.solver_options.ipopt.mumps_mem_percent"),
    ("ipopt_derivative_test", _opts(ipopt__derivative_test="first-order"), "collocation.solver_options.ipopt.derivative_test"),
    ("other_solver_prefix", _opts(fatrop__tol=1e-6), "collocation.solver_options.fatrop.tol"),
    ("no_prefix", _opts(tol=1e-6), "collocation.solver_options.tol"),
    ("casadi_level_option", _opts(expand=True), "collocation.solver_options.expand"),
    ("ipopt_typo", _opts(ipopt__hessian_aproximation="exact"), "collocation.solver_options.ipopt.hessian_aproximation"),
    ("newton_any_option", _opts("newton", newton__tol=1e-6), "collocation.solver_options.newton.tol"),
    ("fatrop_hsllib", _opts("fatrop", fatrop__hsllib="x.so"), "collocation.solver_options.fatrop.hsllib"),
    ("fatrop_tol_negative", _opts("fatrop", fatrop__tol=-1e-6), "collocation.solver_options.fatrop.tol"),
    ("proxqp_backend", _opts("proxqp", proxqp__backend="dense"), "collocation.solver_options.proxqp.backend"),
    ("solver_options_not_mapping", _col(solver_options=["ipopt.tol"]), "collocation.solver_options"),
    ("solver_options_nested", _col(solver_options={"ipopt.tol": {"a": 1}}), "collocation.solver_options.ipopt.tol"),
    # ----------------------------------------------------------- size budget
    ("dt_1e-9", _set("dt", 1.0e-9), "dt"),
    ("dt_1e-7", _set("dt", 1.0e-7), "dt"),
    ("intervals_1e9", _col(intervals=1_000_000_000), "collocation.intervals"),
    ("intervals_1e7", _col(intervals=10_000_000), "collocation.intervals"),
    ("degree_9_intervals_1e6", _col(intervals=1_000_000, degree=9), "collocation.intervals"),
    # the collocation's polynomials on a fine output grid, whatever the mesh (issue 19: 106 s, 4.9 GB)
    ("dt_2e-6_mesh_200", _both(_set("dt", 2e-6), _col(mesh_max_intervals=200)), "dt"),
    # ----------------------------------------------------------- integers a solver's C int would wrap
    ("max_iter_2_32", _col(max_iter=2**32), "collocation.max_iter"),
    ("max_iter_2_31", _col(max_iter=2**31), "collocation.max_iter"),
    ("ipopt_max_iter_2_32", _opts(ipopt__max_iter=2**32), "collocation.solver_options.ipopt.max_iter"),
    ("ipopt_max_iter_2_32_plus_1", _opts(ipopt__max_iter=2**32 + 1), "collocation.solver_options.ipopt.max_iter"),
    ("ipopt_max_iter_2_31", _opts(ipopt__max_iter=2**31), "collocation.solver_options.ipopt.max_iter"),
    ("fatrop_max_iter_2_31", _opts("fatrop", fatrop__max_iter=2**31), "collocation.solver_options.fatrop.max_iter"),
    ("intervals_2_31", _col(intervals=2**31), "collocation.intervals"),
    ("int_5000_digits", _text(_book_text().replace("mass: 25.0", "mass: " + "9" * 5000)), "object.mass"),
    ("int_5000_digits_in_list", _text(_book_text().replace("- 0.2\n", "- " + "1" * 5000 + "\n", 1)), "object.pose[0]"),
    # ----------------------------------------------------------- the spec's own name (printed, titled)
    ("spec_name_esc", _set("name", "x\x1b[2J"), "name"),
    ("spec_name_cr", _set("name", "ok\rfake"), "name"),
    ("spec_name_bidi_override", _set("name", "abc\u202edcba"), "name"),
    ("spec_name_line_separator", _set("name", "a\u2028b"), "name"),
    ("spec_name_too_long", _set("name", "n" * 201), "name"),
    ("spec_name_empty", _set("name", ""), "name"),
    # ----------------------------------------------------------- names
    ("name_comma", _both(_set("contacts[1].name", "arm,2"), _set("elastic.connections[1].contact", "arm,2")), "contacts[1].name"),
    ("name_newline", _set("contacts[1].name", "arm\n2"), "contacts[1].name"),
    ("name_empty", _set("contacts[1].name", ""), "contacts[1].name"),
    ("name_path", _set("contacts[1].name", "../../x"), "contacts[1].name"),
    ("name_dot", _set("contacts[1].name", "a.z"), "contacts[1].name"),
    ("name_trailing_underscore", _set("contacts[1].name", "arm_"), "contacts[1].name"),
    ("name_non_ascii", _set("contacts[1].name", "bras_ü1"), "contacts[1].name"),
    ("name_digit_first", _set("contacts[1].name", "1arm"), "contacts[1].name"),
    ("name_space", _set("contacts[1].name", "arm 2"), "contacts[1].name"),
    ("name_dash", _set("contacts[1].name", "arm-2"), "contacts[1].name"),
    ("name_too_long", _set("contacts[1].name", "a" * 65), "contacts[1].name"),
    ("name_not_string", _set("contacts[1].name", 2), "contacts[1].name"),
    ("object_name_dot", _set("object.name", "obj.c"), "object.name"),
    ("phase_name_space", _set("phases[1].name", "lift off"), "phases[1].name"),
    ("leader_bad", _set("leader", "arm 1"), "leader"),
    ("connection_contact_bad", _set("elastic.connections[1].contact", "arm,2"), "elastic.connections[1].contact"),
    ("force_key_bad", _set("phases[1].forces", {"arm,2": {"z": -100.0}}), "phases[1].forces.arm,2"),
    ("bound_contact_bad", _col(mode="optimal", objective={"coordination": 1.0}, bounds=[{"contact": "a.b", "coord": "z", "upper": 0.0}]),
     "collocation.bounds[0].contact"),
    ("duplicate_node_name", _set("object.name", "arm1"), "contacts[0].name"),
    ("urdf_joint_name", lambda tmp: _set("contacts[0].arm.urdf", _bad_joint_urdf(tmp)), "contacts[0].arm.urdf"),
    # ----------------------------------------------------------- collocation cross-field
    ("bound_unknown_contact", _col(mode="optimal", objective={"coordination": 1.0}, bounds=[{"contact": "arm9", "coord": "z", "upper": 0.0}]),
     "collocation.bounds[0].contact"),
    ("bound_coord_not_in_space", _col(mode="optimal", objective={"coordination": 1.0}, bounds=[{"contact": "arm2", "coord": "x", "upper": 0.0}]),
     "collocation.bounds[0].coord"),
    ("bound_unknown_phase", _col(mode="optimal", objective={"coordination": 1.0},
                                 bounds=[{"contact": "arm2", "coord": "z", "upper": 0.0, "phases": ["lifting", "nope"]}]),
     "collocation.bounds[0].phases[1]"),
    ("bound_coord_unknown", _col(bounds=[{"contact": "arm2", "coord": "w", "upper": 0.0}]), "collocation.bounds[0].coord"),
    ("bound_lower_above_upper", _col(bounds=[{"contact": "arm2", "coord": "z", "lower": 1.0, "upper": 0.0}]), "collocation.bounds[0]"),
    ("bound_none_given", _col(bounds=[{"contact": "arm2", "coord": "z"}]), "collocation.bounds[0]"),
    ("free_phases_unknown", _col(mode="optimal", objective={"coordination": 1.0}, free_phases=["nope"]), "collocation.free_phases[0]"),
    ("free_phases_feasibility", _col(free_phases=["lifting"]), "collocation.free_phases"),
    ("effort_without_joint_space", _col(mode="optimal", objective={"effort": 1.0}), "collocation.objective.effort"),
    ("jerk_degree_2", _col(mode="optimal", degree=2, objective={"jerk": 1.0}), "collocation.objective.jerk"),
    ("internal_force_no_grip", _col(mode="optimal", objective={"internal_force": 1.0}, free_phases=["gripping", "lifting", "motion"]),
     "collocation.objective.internal_force"),
    ("objective_in_feasibility", _col(objective={"coordination": 1.0}), "collocation.objective"),
    ("optimal_without_objective", _col(mode="optimal"), "collocation.objective"),
    ("newton_optimal", _col(solver="newton", mode="optimal", objective={"coordination": 1.0}), "collocation.solver"),
    ("hessian_for_newton", _col(hessian="limited-memory"), "collocation.hessian"),
    ("hessian_equality_casadi", _col(solver="ipopt", hessian="equality", derivatives="casadi"), "collocation.hessian"),
    ("derivatives_unknown", _col(derivatives="numeric"), "collocation.derivatives"),
    ("proxqp_joint_space", _col(solver="proxqp", joint_space=True), "collocation.solver"),
    ("joint_space_without_arms", _both(_del("contacts.0.arm"), _del("contacts.1.arm"), _col(joint_space=True)), "collocation.joint_space"),
    ("degree_10", _col(degree=10), "collocation.degree"),
    ("degree_0", _col(degree=0), "collocation.degree"),
    ("scheme_unknown", _col(scheme="gauss"), "collocation.scheme"),
    ("mode_unknown", _col(mode="opt"), "collocation.mode"),
    ("solver_unknown", _col(solver="snopt"), "collocation.solver"),
    ("intervals_zero", _col(intervals=0), "collocation.intervals"),
    ("intervals_negative", _col(intervals=-5), "collocation.intervals"),
    ("intervals_float", _col(intervals=10.5), "collocation.intervals"),
    ("tol_zero", _col(tol=0.0), "collocation.tol"),
    ("max_iter_zero", _col(max_iter=0), "collocation.max_iter"),
    ("collocation_typo", _col(intervalls=100), "collocation.intervalls"),
    # ----------------------------------------------------------- files and tracebacks
    ("urdf_proc_self_mem", _urdf(lambda tmp: "/proc/self/mem"), "contacts[0].arm.urdf"),
    ("urdf_dev_zero", _urdf(lambda tmp: "/dev/zero"), "contacts[0].arm.urdf"),
    ("urdf_directory", _urdf(lambda tmp: str(MODELS)), "contacts[0].arm.urdf"),
    ("urdf_fifo", lambda tmp: _urdf(lambda t: _fifo(t))(tmp), "contacts[0].arm.urdf"),
    ("urdf_missing", _urdf(lambda tmp: str(tmp / "none.urdf")), "contacts[0].arm.urdf"),
    ("urdf_huge", _urdf(lambda tmp: _sparse(tmp, "huge.urdf", 200 * 1024 * 1024)), "contacts[0].arm.urdf"),
    ("urdf_not_utf8", _urdf(lambda tmp: (tmp / "latin.urdf").write_bytes(b"<robot name='\xe9'/>") or str(tmp / "latin.urdf")),
     "contacts[0].arm.urdf"),
    ("table_proc_self_mem", _table_case(lambda tmp: "/proc/self/mem"), "phases[2].forces.arm2.z"),
    ("table_directory", _table_case(lambda tmp: str(MODELS)), "phases[2].forces.arm2.z"),
    ("table_not_utf8", _table_case(lambda tmp: _table(tmp, b"t,z\n0,\xff\n")), "phases[2].forces.arm2.z"),
    ("table_huge", _table_case(lambda tmp: _sparse(tmp, "huge.csv", 200 * 1024 * 1024)), "phases[2].forces.arm2.z"),
    ("spec_not_utf8", _text(b"name: caf\xe9\n"), "<file>"),
    ("spec_utf16", _text("name: x\n".encode("utf-16")), "<file>"),
    ("spec_nul_byte", _text("name: x\x00\n"), "<file>"),
    ("deep_flow_list", _text(DEEP_FLOW), "<file>"),
    ("deep_flow_map", _text(DEEP_MAP), "<file>"),
    ("billion_laughs", _text(LAUGHS), "<file>"),
    ("merge_key", _text("base: &b {mass: 1.0}\nobject: {<<: *b}\n"), "<file>"),
    ("python_tag", _text("name: !!python/object/apply:os.system ['true']\n"), "<file>"),
    ("huge_spec_file", lambda tmp: Path(_sparse(tmp, "huge.yaml", 20 * 1024 * 1024)), "<file>"),
    ("too_many_values", _text("name: x\nextra: [" + "1," * 2_000_000 + "1]\n"), "<file>"),
    ("empty_file", _text(""), "<root>"),
    ("top_level_list", _text("- 1\n- 2\n"), "<root>"),
    ("yaml_syntax", _text("name: [unclosed\n"), "<file>"),
    ("tab_indent", _text("name: x\nobject:\n\tmass: 1\n"), "<file>"),
    # ----------------------------------------------------------- YAML 1.1 surprises
    ("mass_yes", _text(_book_text().replace("mass: 25.0", "mass: yes")), "object.mass"),
    ("mass_true", _text(_book_text().replace("mass: 25.0", "mass: true")), "object.mass"),
    ("mass_on", _text(_book_text().replace("mass: 25.0", "mass: on")), "object.mass"),
    ("damping_yes", _text(_book_text().replace("damping: false", "damping: yes")), "damping"),
    ("damping_off", _text(_book_text().replace("damping: false", "damping: off")), "damping"),
    ("dt_sexagesimal", _text(_book_text().replace("dt: 0.0005", "dt: 1:30")), "dt"),
    ("t_end_sexagesimal", _set("phases[0].t_end", "1:00"), "phases[0].t_end"),
    ("mass_octal_looking", _text(_book_text().replace("mass: 25.0", "mass: 025")), "object.mass"),
    ("t_end_date", _text(_book_text().replace("t_end: 4.0", "t_end: 2024-01-04")), "phases[2].t_end"),
    ("mass_nan", _text(_book_text().replace("mass: 25.0", "mass: .nan")), "object.mass"),
    ("mass_inf", _text(_book_text().replace("mass: 25.0", "mass: .inf")), "object.mass"),
    ("gravity_minus_inf", _set("gravity", float("-inf")), "gravity"),
    ("pose_nan", _set("object.pose", [float("nan")]), "object.pose[0]"),
    ("stiffness_inf", _set("elastic.connections[0].stiffness", float("inf")), "elastic.connections[0].stiffness"),
    ("profile_value_bool", _set("phases[1].forces.arm2.z", {"kind": "hold", "value": True}), "phases[1].forces.arm2.z.value"),
    ("verbose_string", _col(verbose="yes"), "collocation.verbose"),
    # ----------------------------------------------------------- duplicate keys
    ("dup_top_level", _text(_book_text() + "dt: 0.001\n"), "dt"),
    ("dup_in_flow_map", _text(_book_text().replace("mass: 25.0", "mass: 25.0, mass: 30.0") if "{" in _book_text() else
                              _book_text().replace("  mass: 25.0\n", "  mass: 25.0\n  mass: 30.0\n")), "object.mass"),
    ("dup_in_list_item", _text(_book_text().replace("- name: arm1\n", "- name: arm1\n  name: arm3\n", 1)), "contacts[0].name"),
    ("dup_in_phase", _text(_book_text().replace("  kind: gripping\n", "  kind: gripping\n  kind: motion\n", 1)), "phases[0].kind"),
    ("dup_collocation", _text(_book_text() + "collocation: {degree: 3, degree: 4}\n"), "collocation.degree"),
    # ----------------------------------------------------------- values and structure
    ("mass_negative", _set("object.mass", -1.0), "object.mass"),
    ("mass_zero", _set("object.mass", 0.0), "object.mass"),
    ("contact_mass_negative", _set("contacts[0].mass", -0.5), "contacts[0].mass"),
    ("gravity_negative", _set("gravity", -9.81), "gravity"),
    ("dt_zero", _set("dt", 0.0), "dt"),
    ("dt_negative", _set("dt", -0.001), "dt"),
    ("phases_empty", _set("phases", []), "phases"),
    ("one_contact", lambda d: d["contacts"].pop(), "contacts"),
    ("phases_overlap", _set("phases[1].t_end", 0.5), "phases[1].t_end"),
    ("phase_zero_length", _set("phases[1].t_end", 1.0), "phases[1].t_end"),
    ("dt_not_dividing", _set("dt", 0.0007), "phases[0].t_end"),
    ("huge_pose_list", _set("object.pose", [0.2] * 100_000), "object.pose"),
    ("contacts_string", _set("contacts", "arm1, arm2"), "contacts"),
    ("phases_number", _set("phases", 5), "phases"),
    ("object_list", _set("object", [1, 2]), "object"),
    ("unknown_top_key", _set("stifness", 1.0), "stifness"),
    ("unknown_connection_key", _set("elastic.connections[0].stifness", 1.0), "elastic.connections[0].stifness"),
    ("missing_leader", _del("leader"), "leader"),
    ("leader_not_contact", _set("leader", "object"), "leader"),
    ("profile_kind_unknown", _set("phases[1].trajectory.z", {"kind": "spline", "start": 0.2, "end": 0.3}), "phases[1].trajectory.z"),
    ("exponential_ratio", _set("phases[0].forces.arm2.z", {"kind": "exponential", "base": -20.0, "end": -30.0}), "phases[0].forces.arm2.z"),
    ("sine_period_zero", _set("phases[2].trajectory.z.period", 0.0), "phases[2].trajectory.z.period"),
    ("force_on_leader", _set("phases[1].forces", {"arm2": {"z": -100.0}, "arm1": {"z": 1.0}}), "phases[1].forces.arm1"),
    ("coordinated_without_grip", _both(_set("phases[0].kind", "motion"), _set("phases[1].forces", "coordinated")), "phases[1].forces"),
    ("pose_jump", _set("phases[1].trajectory.z", {"kind": "smoothstep", "start": 0.25, "end": 0.3}), "phases[1].trajectory.z"),
    ("q_guess_length", _set("contacts[0].arm.q_guess", [0.0, 0.0]), "contacts[0].arm.q_guess"),
    ("urdf_frame_unknown", _set("contacts[0].arm.frame", "nope"), "contacts[0].arm.frame"),
    ("base_xyz_length", _set("contacts[0].arm.base", {"xyz": [0.0, 0.0]}), "contacts[0].arm.base.xyz"),
]


def _write(case, tmp: Path) -> Path:
    """The case as a spec file in ``tmp``."""
    _id, change, _ = case
    if callable(change) and change.__code__.co_varnames[:1] == ("tmp",):
        change = change(tmp)
    if isinstance(change, Path):
        return change
    path = tmp / "spec.yaml"
    if isinstance(change, bytes):
        path.write_bytes(change)
    elif isinstance(change, str):
        path.write_text(change)
    else:
        data = copy.deepcopy(BASE)
        change(data)
        path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return path


def test_corpus_is_large_and_ids_unique():
    ids = [c[0] for c in CASES]
    assert len(ids) >= 100 and len(set(ids)) == len(ids)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_refused_at_load(case, tmp_path):
    path = _write(case, tmp_path)
    tic = time.perf_counter()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(SpecError) as info:
        load(path)
    assert time.perf_counter() - tic < 10.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 1024 * 1024  # kB: under 1 GB more
    err = info.value
    assert err.path == case[2], str(err)
    assert str(err).startswith(f"{case[2]}: ") and err.message
    assert "Traceback" not in str(err)


# one per class, through the real command line
CLI_CASES = ["ipopt_hsllib", "ipopt_output_file", "dt_1e-9", "intervals_1e9", "name_comma", "urdf_joint_name",
             "int_5000_digits", "spec_name_esc", "ipopt_max_iter_2_32",
             "bound_coord_not_in_space", "free_phases_unknown", "newton_optimal", "spec_not_utf8", "deep_flow_list",
             "urdf_proc_self_mem", "urdf_directory", "urdf_fifo", "huge_spec_file", "mass_yes", "mass_true",
             "dup_top_level", "billion_laughs", "too_many_values", "mass_negative", "phases_overlap", "table_proc_self_mem"]


def _limit():
    gb = 1024 ** 3
    resource.setrlimit(resource.RLIMIT_AS, (gb, gb))


@pytest.mark.parametrize("name", CLI_CASES)
def test_cli_validate_exits_2(name, tmp_path):
    case = next(c for c in CASES if c[0] == name)
    path = _write(case, tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    tic = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "ocp", "validate", str(path)], capture_output=True, text=True,
                       timeout=60, env=env, preexec_fn=_limit, cwd=tmp_path)
    assert time.perf_counter() - tic < 30.0  # interpreter + CasADi start-up included; the check itself < 10 s
    assert p.returncode == 2, (p.stdout, p.stderr)
    out = p.stdout + p.stderr
    assert "Traceback" not in out
    assert case[2] in out


def test_the_largest_spec_the_reader_accepts_is_read_within_10_s_and_1_gb(tmp_path):
    """Just under the reader's node limit, with the cheapest scalars: still read (and refused for its key) in time."""
    from ocp.core.yamlio import MAX_NODES

    path = tmp_path / "spec.yaml"
    path.write_text(_book_text() + "extra: [" + ",".join(["1"] * (MAX_NODES - 500)) + "]\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    # CPU time: the machine's load must not decide the test
    code = "import sys, time; from ocp.spec import load\ntic = time.process_time()\ntry:\n    load(sys.argv[1])\n" \
           "except Exception as e:\n    print(type(e).__name__, getattr(e, 'path', ''), time.process_time() - tic)"
    p = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120, env=env,
                       preexec_fn=_limit)
    name, where, seconds = p.stdout.split()
    assert (name, where) == ("SpecError", "extra") and float(seconds) < 10.0, p.stderr


def test_memory_budget_comes_from_the_environment_only(tmp_path, monkeypatch):
    spec = tmp_path / "spec.yaml"
    spec.write_text(_book_text().replace("dt: 0.0005", "dt: 0.0000005"))  # 8·10⁶ samples, ~20 GB with collocation
    with pytest.raises(SpecError, match="OCP_MEMORY_BUDGET_GB") as info:
        load(spec)
    assert info.value.path == "dt" and "samples" in str(info.value) and "GB" in str(info.value)
    monkeypatch.setenv("OCP_MEMORY_BUDGET_GB", "0.01")
    with pytest.raises(SpecError, match="budget of 0.01 GB"):
        load(MODELS / "book_linear.yaml")
    monkeypatch.setenv("OCP_MEMORY_BUDGET_GB", "lots")
    with pytest.raises(SpecError) as info:
        load(MODELS / "book_linear.yaml")
    assert info.value.path == "OCP_MEMORY_BUDGET_GB"
    # no key of the spec raises it
    text = _book_text() + "memory_budget_gb: 100\n"
    spec.write_text(text)
    monkeypatch.delenv("OCP_MEMORY_BUDGET_GB")
    with pytest.raises(SpecError, match="unknown key"):
        load(spec)


def test_unknown_key_did_you_mean(tmp_path):
    case = ("x", _set("elastic.connections[0].stifness", 1.0), "")
    with pytest.raises(SpecError, match="did you mean 'stiffness'"):
        load(_write(case, tmp_path))


def test_refused_option_lists_the_allowed_names(tmp_path):
    case = ("x", _opts(ipopt__hsllib="libhsl.so"), "")
    with pytest.raises(SpecError) as info:
        load(_write(case, tmp_path))
    assert "ipopt.mumps_pivot_order" in str(info.value) and "ipopt.hessian_approximation" in str(info.value)


ALLOWED_RUN = {
    "ipopt.tol": 1e-9, "ipopt.acceptable_tol": 1e-7, "ipopt.max_iter": 200, "ipopt.max_wall_time": 100.0,
    "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.hessian_approximation": "exact",
    "ipopt.limited_memory_max_history": 8, "ipopt.mu_strategy": "adaptive", "ipopt.mu_oracle": "quality-function",
    "ipopt.mu_init": 0.1, "ipopt.nlp_scaling_method": "gradient-based", "ipopt.bound_push": 0.01,
    "ipopt.linear_solver": "mumps", "ipopt.mumps_mem_percent": 1000, "ipopt.mumps_pivot_order": 7,
    "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0, "ipopt.mumps_pivtol": 1e-6,
    "ipopt.timing_statistics": "no",
}


ALLOWED_FATROP = {"fatrop.tol": 1e-9, "fatrop.max_iter": 200, "fatrop.acceptable_iter": 15, "fatrop.mu_init": 0.1,
                  "fatrop.bound_push": 0.01, "fatrop.bound_frac": 0.01, "fatrop.print_level": 0}
ALLOWED_PROXQP = {"proxqp.eps_abs": 1e-9, "proxqp.eps_rel": 0.0, "proxqp.max_iter": 10_000, "proxqp.verbose": False,
                  "proxqp.default_rho": 1e-6, "proxqp.default_mu_eq": 1e-3, "proxqp.default_mu_in": 1e-1}


@pytest.mark.parametrize("solver, options", [("ipopt", ALLOWED_RUN), ("fatrop", ALLOWED_FATROP), ("proxqp", ALLOWED_PROXQP)])
def test_a_solve_with_every_allowed_option_class_writes_no_file(solver, options, tmp_path, monkeypatch):
    from ocp.pipeline import solve

    work, spec_dir = tmp_path / "work", tmp_path / "spec"
    work.mkdir()
    spec_dir.mkdir()
    data = copy.deepcopy(BASE)
    data["dt"] = 0.05  # output grid = mesh (80 intervals over 4 s)
    data["collocation"] = {"intervals": 80, "solver": solver, "solver_options": options}
    path = spec_dir / "spec.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    monkeypatch.chdir(work)
    before = {p for p in tmp_path.rglob("*")}
    nom = solve(load(path), method="collocation", joints=False)
    assert nom.meta.status.value == "solved"
    assert abs(nom["F.arm2.z"][0] - (-40.0)) < 1e-6  # eq. (268) at t = 0: 2·F0 (the book's −40 N)
    assert {p for p in tmp_path.rglob("*")} == before
    assert not list(work.iterdir())


def _ipopt_documentation() -> dict:
    """The installed IPOPT's own option documentation: name → ("num", lo, lo_op, hi_op, hi) or ("enum", values)."""
    import re

    code = ("import casadi as ca; x = ca.SX.sym('x'); ca.nlpsol('s', 'ipopt', {'x': x, 'f': x**2}, "
            "{'ipopt.print_options_documentation': 'yes', 'ipopt.print_advanced_options': 'yes', "
            "'ipopt.print_level': 5})(x0=1)")
    text = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    lines = text.splitlines()
    num = re.compile(r"^(\w+)\s+(\S+)\s+(<=|<)\s+\(\s*\S+\)\s+(<=|<)\s+(\S+)\s*$")
    enum = re.compile(r'^(\w+)\s+\(".*"\)\s*$')
    docs = {}
    for i, line in enumerate(lines):
        if (m := num.match(line)):
            docs[m[1]] = ("num", float(m[2]), m[3], m[4], float(m[5]))
        elif (m := enum.match(line)):
            values, j = [], i + 1
            while j < len(lines) and not num.match(lines[j]) and not enum.match(lines[j]):
                if lines[j].startswith("    - "):
                    values.append(lines[j].split()[1])
                j += 1
            docs[m[1]] = ("enum", values)
    return docs


def test_every_allowed_ipopt_option_is_a_number_or_an_enumeration_per_ipopts_own_documentation():
    """The allow-list against the installed IPOPT: no free-form string option (a path, a library) is
    allowed, every enumerated value exists, and every range lies inside IPOPT's."""
    from ocp.spec.solvers import IPOPT, Choice, Number

    docs = _ipopt_documentation()
    assert len(docs) > 200
    for name, rule in IPOPT.items():
        if name == "sb":  # undocumented yes/no switch (banner)
            continue
        assert name in docs, name
        kind = docs[name]
        if isinstance(rule, Choice):
            assert kind[0] == "enum", name
            assert set(rule.values) <= set(kind[1]), (name, rule.values, kind[1])
        else:
            assert isinstance(rule, Number) and kind[0] == "num", name
            lo, lo_op, hi_op, hi = kind[1:]
            assert rule.lo > lo or (rule.lo == lo and (lo_op == "<=" or not rule.closed[0])), (name, rule, kind)
            assert rule.hi < hi or (rule.hi == hi and (hi_op == "<=" or not rule.closed[1])), (name, rule, kind)
    # the options that name files or libraries are documented by IPOPT and refused by us
    for name in ("output_file", "option_file_name", "hsllib", "pardisolib"):
        assert name in docs and name not in IPOPT


def test_budget_estimate_bounds_a_measured_solve_from_above():
    """The size estimate against the peak RSS of a real collocation solve (book example, N = 2000)."""
    from ocp.spec.budget import estimate
    from ocp.spec import with_collocation

    code = ("import sys; from ocp.pipeline import solve; from ocp.spec import load, with_collocation\n"
            "spec = with_collocation(load(sys.argv[1]), intervals=2000)\n"
            "solve(spec, method='collocation')\n"
            # VmHWM, not ru_maxrss: Linux carries the parent's high-water mark across fork + exec
            "print(int(open('/proc/self/status').read().split('VmHWM:')[1].split()[0]) * 1024)")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, "-c", code, str(MODELS / "book_linear.yaml")], capture_output=True, text=True,
                       timeout=300, env=env)
    peak = float(p.stdout.split()[-1])
    est = estimate(with_collocation(load(MODELS / "book_linear.yaml"), intervals=2000), joints=2)["bytes"]
    assert peak < est < 5 * peak, (peak, est)
