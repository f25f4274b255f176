"""The YAML spec: shipped models load, round trips, JSON Schema, and one case per validator.

Every bad input is one change to a shipped example and must raise ``SpecError`` whose message
starts with the YAML path of the offending entry and says what was expected.
"""
from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ocp.errors import SpecError
from ocp.spec import COORDS, Spec, json_schema, load, parse

MODELS = Path(__file__).resolve().parents[2] / "models"
SHIPPED = ["book_linear", "book_linear_damped", "planar_two_arm", "spatial_three_arm"]

CP, CK, DP, DK = 20e3, 10e3, 500.0, 1000.0  # the book example's springs and dampers (models/book_linear.yaml, section 5.4.5)


def raw(name: str) -> dict:
    """A shipped spec as plain YAML data, to be changed by one entry."""
    return yaml.safe_load((MODELS / f"{name}.yaml").read_text())


def book_matrix() -> dict:
    """The book example with K given as a matrix over [arm1, object, arm2] (variant a)."""
    data = raw("book_linear")
    data["elastic"] = {
        "kind": "matrix",
        "order": ["arm1", "object", "arm2"],
        "K": [[CP, -CP, 0.0], [-CP, CP + CK, -CK], [0.0, -CK, CK]],
        "D": [[DP, -DP, 0.0], [-DP, DP + DK, -DK], [0.0, -DK, DK]],
    }
    return data


def rejects(data, path: str, expectation: str, base_dir: Path = MODELS):
    """parse(data) must raise a SpecError that starts with ``path`` and says ``expectation``."""
    pattern = "^" + re.escape(path) + r": .*" + expectation
    with pytest.raises(SpecError, match=pattern) as info:
        parse(data, base_dir=base_dir)
    assert info.value.path == path
    return info.value


# ------------------------------------------------------------------ loading the shipped models

@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_model_loads(name):
    spec = load(MODELS / f"{name}.yaml")
    assert isinstance(spec, Spec)
    assert spec.name == name
    assert spec.base_dir == MODELS
    assert spec.node_names[0] == spec.leader and spec.node_names[-1] == spec.object.name
    assert spec.coords == COORDS[spec.space]
    assert len(spec.hash) == 64


def test_book_example_numbers():
    spec = load(MODELS / "book_linear.yaml")
    assert (spec.space, spec.leader, spec.conditions, spec.damping) == ("line", "arm1", "object", False)
    assert spec.object.mass == 25.0 and spec.dt == 0.0005
    assert [p.t_end for p in spec.phases] == [1.0, 2.0, 4.0]
    assert spec.followers == ("arm2",)
    assert load(MODELS / "book_linear_damped.yaml").damping is True


@pytest.mark.parametrize("name", SHIPPED)
def test_round_trip(name):
    spec = parse(raw(name), base_dir=MODELS)
    again = parse(spec.model_dump(), base_dir=MODELS)
    assert again == spec
    assert again.hash == spec.hash
    # and through JSON text, as a result file would carry it
    assert parse(json.loads(spec.model_dump_json()), base_dir=MODELS) == spec


def test_hash_changes_with_content():
    a = parse(raw("book_linear"), base_dir=MODELS)
    data = raw("book_linear")
    data["object"]["mass"] = 25.5
    assert parse(data, base_dir=MODELS).hash != a.hash


def test_json_schema_is_json_and_names_top_level_keys():
    schema = json.loads(json.dumps(json_schema()))
    assert schema["type"] == "object"
    for key in ("name", "space", "object", "contacts", "leader", "elastic", "conditions",
                "damping", "dt", "phases", "collocation"):
        assert key in schema["properties"], key
    assert set(schema["required"]) >= {"name", "space", "object", "contacts", "leader", "elastic", "conditions", "dt", "phases"}
    assert schema.get("additionalProperties") is False


def test_matrix_spec_of_book_example_loads_and_matches_connections():
    from ocp.spec.linear import stiffness_damping

    spec = parse(book_matrix(), base_dir=MODELS)
    ref = parse(raw("book_linear"), base_dir=MODELS)
    K, D = stiffness_damping(spec)
    K_ref, D_ref = stiffness_damping(ref)
    np.testing.assert_allclose(K, K_ref)
    np.testing.assert_allclose(D, D_ref)


# --------------------------------------------------------------------------------- structure

def test_unknown_top_level_key():
    data = raw("book_linear")
    data["colour"] = "red"
    rejects(data, "colour", "unknown key")


def test_unknown_nested_key():
    data = raw("planar_two_arm")
    data["elastic"]["connections"][1]["stifness"] = 1.0
    rejects(data, "elastic.connections[1].stifness", "unknown key")


def test_unknown_key_inside_force_profile():
    data = raw("book_linear")
    data["phases"][0]["forces"]["arm2"]["z"]["rate"] = 1.0
    err = rejects(data, "phases[0].forces.arm2.z.rate", "unknown key")
    assert "coordinated" not in str(err)  # the other branch of the union stays silent


def test_paths_survive_nodes_named_like_union_tags():
    """A follower called ``table`` (a profile kind) still gets its own YAML path."""
    data = raw("book_linear")
    data["contacts"][1]["name"] = "table"
    data["elastic"]["connections"][1]["contact"] = "table"
    for ph in data["phases"]:
        ph["forces"] = {"table": ph["forces"]["arm2"]}
    parse(data, base_dir=MODELS)
    data["phases"][1]["forces"]["table"]["z"] = {"kind": "linear", "start": -100.0}
    rejects(data, "phases[1].forces.table.z.end", "expected this key, it is missing")


def test_missing_required_key():
    data = raw("book_linear")
    del data["object"]["mass"]
    rejects(data, "object.mass", "expected this key")


def test_missing_key_named_like_a_union_tag():
    data = raw("book_linear")
    del data["elastic"]["connections"]
    rejects(data, "elastic.connections", "expected this key, it is missing")


def test_not_a_mapping_top_level():
    with pytest.raises(SpecError, match=r"^<root>: expected a mapping at the top level, got list"):
        parse([1, 2], base_dir=MODELS)


def test_invalid_yaml_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nobject: {mass: 1\n")
    with pytest.raises(SpecError, match=r"^<file>: expected a valid YAML file"):
        load(bad)


def test_empty_yaml_file(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing\n")
    with pytest.raises(SpecError, match=r"^<root>: expected a mapping at the top level"):
        load(empty)


def test_missing_file(tmp_path):
    with pytest.raises(SpecError, match=r"^<file>: expected an existing spec file, .*nope\.yaml"):
        load(tmp_path / "nope.yaml")


def test_non_finite_number():
    data = raw("book_linear")
    data["dt"] = float("nan")
    rejects(data, "dt", "finite number")


def test_unknown_space():
    data = raw("book_linear")
    data["space"] = "cubic"
    rejects(data, "space", "'line', 'planar' or 'spatial'")


def test_unknown_profile_kind():
    data = raw("book_linear")
    data["phases"][1]["trajectory"]["z"]["kind"] = "cosine"
    rejects(data, "phases[1].trajectory.z", r"expected kind one of .*'smoothstep'.* \(got 'cosine'\)")


def test_profile_that_is_neither_number_nor_mapping():
    data = raw("book_linear")
    data["phases"][1]["forces"]["arm2"]["z"] = "-100 N"
    rejects(data, "phases[1].forces.arm2.z", "expected a number .* or a profile mapping")


def test_forces_string_other_than_coordinated():
    data = raw("spatial_three_arm")
    data["phases"][1]["forces"] = "coordinate"
    rejects(data, "phases[1].forces", "'coordinated'")


# ------------------------------------------------------------------------------------ sizes

def test_object_pose_size():
    data = raw("planar_two_arm")
    data["object"]["pose"] = [0.5, 0.4]
    rejects(data, "object.pose", r"expected 3 values \['x', 'z', 'ry'\], got 2")


def test_contact_pose_size():
    data = raw("book_linear")
    data["contacts"][1]["pose"] = [0.25, 0.0]
    rejects(data, "contacts[1].pose", r"expected 1 values \['z'\], got 2")


def test_offset_size():
    data = raw("spatial_three_arm")
    data["elastic"]["connections"][2]["offset"] = [-0.075, -0.13]
    rejects(data, "elastic.connections[2].offset", "expected 3 value")


def test_stiffness_diagonal_size():
    data = raw("planar_two_arm")
    data["elastic"]["connections"][0]["stiffness"] = [20e3, 20e3]
    rejects(data, "elastic.connections[0].stiffness", "expected 3 diagonal entries, got 2")


def test_stiffness_scalar_is_ambiguous_in_planar():
    data = raw("planar_two_arm")
    data["elastic"]["connections"][0]["stiffness"] = 20e3
    rejects(data, "elastic.connections[0].stiffness", "expected a list of 3 or a 3×3 matrix")


def test_stiffness_full_matrix_size():
    data = raw("planar_two_arm")
    data["elastic"]["connections"][0]["stiffness"] = [[20e3, 0.0], [0.0, 20e3]]
    rejects(data, "elastic.connections[0].stiffness", "expected a 3×3 matrix, got 2×2")


def test_matrix_K_size():
    data = book_matrix()
    data["elastic"]["K"] = [[CP, -CP], [-CP, CP]]
    rejects(data, "elastic.K", r"expected a 3×3 matrix \(n = 1 coordinates × 3 nodes\)")


def test_matrix_D_ragged():
    data = book_matrix()
    data["elastic"]["D"][1] = [-DP, DP + DK]
    rejects(data, "elastic.D", "expected a 3×3 matrix")


def test_matrix_order_must_name_every_node():
    data = book_matrix()
    data["elastic"]["order"] = ["arm1", "object", "arm3"]
    rejects(data, "elastic.order", "expected every node once")


def test_matrix_needs_contact_poses():
    data = book_matrix()
    del data["contacts"][0]["pose"]
    rejects(data, "contacts[0].pose", "needs every contact's unloaded pose")


# ----------------------------------------------------------------------------- matrix K, D

def _with_K(K, key="K"):
    data = book_matrix()
    data["elastic"][key] = np.asarray(K, dtype=float).tolist()
    return data


K_BOOK = np.array([[CP, -CP, 0.0], [-CP, CP + CK, -CK], [0.0, -CK, CK]])
D_BOOK = np.array([[DP, -DP, 0.0], [-DP, DP + DK, -DK], [0.0, -DK, DK]])


def test_matrix_K_not_symmetric():
    K = K_BOOK.copy()
    K[0, 1] += 1.0
    rejects(_with_K(K), "elastic.K", "expected a symmetric matrix")


def test_matrix_K_not_psd():
    K = K_BOOK.copy()
    K[:2, :2] = [[-CP, CP], [CP, -CP + CK]]  # c_p → −c_p: still symmetric, rigid motion still free
    rejects(_with_K(K), "elastic.K", "expected positive semidefinite")


def test_matrix_K_plus_eps_identity_lacks_rigid_null_space():
    rejects(_with_K(K_BOOK + 1e-2 * np.eye(3)), "elastic.K", "expected the rigid-body motions .* in the null space of K")


def test_matrix_K_wrong_entry_lacks_rigid_null_space():
    K = K_BOOK.copy()
    K[2, 2] += 1.0
    rejects(_with_K(K), "elastic.K", "expected the rigid-body motions .* in the null space of K")


def test_matrix_K_zero_has_wrong_rank():
    rejects(_with_K(np.zeros((3, 3))), "elastic.K", r"expected rank 2 \(null space = the 1 rigid-body motions\), got rank 0")


def test_matrix_D_not_psd():
    D = D_BOOK.copy()
    D[:2, :2] = [[-DP, DP], [DP, -DP + DK]]
    rejects(_with_K(D, key="D"), "elastic.D", "expected positive semidefinite")


def test_matrix_D_lacks_rigid_null_space():
    rejects(_with_K(D_BOOK + np.eye(3), key="D"), "elastic.D", "expected the rigid-body motions .* null space of D")


def test_leader_with_singular_stiffness_block():
    # A chain arm1 – arm2 – object: symmetric, PSD, rank 2 with the rigid null space, but the
    # leader is not connected to the object, so c_v = 0 and (241) cannot give its motion.
    K = [[CP, 0.0, -CP], [0.0, CK, -CK], [-CP, -CK, CP + CK]]
    err = rejects(_with_K(K), "elastic.K", "the leader 'arm1' has a singular stiffness block")
    assert "(241)" in str(err)


def test_leader_with_singular_damping_block_matrix():
    data = _with_K([[0.0, 0.0, 0.0], [0.0, DK, -DK], [0.0, -DK, DK]], key="D")
    data["damping"] = True
    rejects(data, "elastic.D", "the leader 'arm1' has a singular damping block D_cv")


# ----------------------------------------------------------------------- connections variant

def test_connection_stiffness_not_positive_definite():
    data = raw("book_linear")
    data["elastic"]["connections"][0]["stiffness"] = 0.0
    rejects(data, "elastic.connections[0].stiffness", "expected positive definite")


def test_connection_damping_negative():
    data = raw("planar_two_arm")
    data["elastic"]["connections"][1]["damping"] = [50.0, -50.0, 0.5]
    rejects(data, "elastic.connections[1].damping", "expected positive semidefinite")


def test_connection_for_unknown_contact():
    data = raw("book_linear")
    data["elastic"]["connections"][1]["contact"] = "arm3"
    rejects(data, "elastic.connections[1].contact", r"expected one of the contacts \['arm1', 'arm2'\], got 'arm3'")


def test_two_connections_for_one_contact():
    data = raw("book_linear")
    data["elastic"]["connections"][1]["contact"] = "arm1"
    rejects(data, "elastic.connections[1].contact", "expected exactly one connection per contact")


def test_contact_without_connection():
    data = raw("book_linear")
    data["elastic"]["connections"].pop()
    rejects(data, "elastic.connections", "expected exactly one connection per contact, 'arm2' has none")


def test_contact_pose_contradicts_connection_offset():
    data = raw("book_linear")
    data["contacts"][1]["pose"] = [0.26]
    rejects(data, "contacts[1].pose", r"expected the pose implied by the connection's offset/angle, \[0\.25")


def test_line_connection_with_angle():
    data = raw("book_linear")
    data["elastic"]["connections"][0]["angle"] = 0.1
    rejects(data, "elastic.connections[0].angle", "a line system has no orientation")


def test_leader_singular_damping_block_book_dp_zero():
    data = raw("book_linear_damped")
    data["elastic"]["connections"][0]["damping"] = 0.0  # d_p = 0
    err = rejects(data, "elastic.connections[0].damping", "the leader 'arm1' has a singular damping block D_cv")
    assert "damping: true and conditions: object" in str(err)


def test_dp_zero_is_fine_without_damping():
    data = raw("book_linear")
    data["elastic"]["connections"][0]["damping"] = 0.0
    parse(data, base_dir=MODELS)


def test_massless_follower_singular_damping_block():
    data = raw("book_linear_damped")
    data["elastic"]["connections"][1]["damping"] = 0.0  # d_k = 0
    rejects(data, "elastic.connections[1].damping", "the massless follower 'arm2' has a singular damping block")


# ----------------------------------------------------------------------- masses and inertia

@pytest.mark.parametrize("mass", [0.0, -1.0])
def test_object_mass_not_positive(mass):
    data = raw("book_linear")
    data["object"]["mass"] = mass
    rejects(data, "object.mass", "greater than 0")


def test_contact_mass_negative():
    data = raw("book_linear")
    data["contacts"][0]["mass"] = -0.5
    rejects(data, "contacts[0].mass", "greater than or equal to 0")


def test_missing_inertia_in_planar():
    data = raw("planar_two_arm")
    del data["object"]["inertia"]
    rejects(data, "object.inertia", r"expected an inertia \(planar: I_yy")


def test_inertia_not_positive():
    data = raw("spatial_three_arm")
    data["object"]["inertia"] = [0.05, 0.0, 0.1]
    rejects(data, "object.inertia", "expected a symmetric positive definite inertia")


def test_inertia_in_line():
    data = raw("book_linear")
    data["object"]["inertia"] = 1.0
    rejects(data, "object.inertia", "expected no inertia")


def test_inertia_for_massless_contact():
    data = raw("planar_two_arm")
    data["contacts"][0]["inertia"] = 0.01
    rejects(data, "contacts[0].inertia", r"a massless contact \(mass: 0\) takes no inertia")


def test_massive_contact_needs_inertia_in_planar():
    data = raw("planar_two_arm")
    data["contacts"][1]["mass"] = 0.5
    rejects(data, "contacts[1].inertia", "expected an inertia")


# ------------------------------------------------------------------------- names and leader

def test_unknown_leader():
    data = raw("book_linear")
    data["leader"] = "arm3"
    rejects(data, "leader", r"expected one of the contacts \['arm1', 'arm2'\], got 'arm3'")


def test_duplicate_contact_names():
    data = raw("book_linear")
    data["contacts"][1]["name"] = "arm1"
    rejects(data, "contacts[1].name", "expected a unique node name, 'arm1' is already used by contacts\\[0\\]\\.name")


def test_contact_named_like_the_object():
    data = raw("book_linear")
    data["contacts"][1]["name"] = "object"
    rejects(data, "contacts[1].name", "expected a unique node name, 'object' is already used by object.name")


def test_duplicate_phase_names():
    data = raw("book_linear")
    data["phases"][2]["name"] = "lifting"
    rejects(data, "phases[2].name", "expected unique phase names")


def test_too_few_contacts():
    data = raw("book_linear")
    data["contacts"] = data["contacts"][:1]
    rejects(data, "contacts", "at least 2 items")


# ----------------------------------------------------------------------------------- phases

def test_phase_times_must_increase():
    data = raw("book_linear")
    data["phases"][1]["t_end"] = 1.0
    rejects(data, "phases[1].t_end", "expected phase end times to increase, got 1.0 after 1.0")


def test_first_phase_must_end_after_t_start():
    data = raw("book_linear")
    data["t_start"] = 1.5
    rejects(data, "phases[0].t_end", "expected phase end times to increase")


def test_phase_duration_multiple_of_dt():
    data = raw("book_linear")
    data["phases"][0]["t_end"] = 1.0002
    rejects(data, "phases[0].t_end", "expected the phase duration 1.0002 s to be a multiple of dt = 0.0005 s")


def test_gripping_after_motion():
    data = raw("book_linear")
    data["phases"][2]["kind"] = "gripping"
    rejects(data, "phases[2].kind", "expected gripping phases before the motion phases")


def test_unknown_phase_kind():
    data = raw("book_linear")
    data["phases"][0]["kind"] = "squeeze"
    rejects(data, "phases[0].kind", "'gripping' or 'motion'")


def test_trajectory_jumps_at_phase_boundary():
    data = raw("book_linear")
    data["phases"][1]["trajectory"]["z"]["start"] = 0.21
    rejects(data, "phases[1].trajectory.z", r"expected the object pose to start where phase 'gripping' ends \(0\.2\), got 0\.21")


def test_trajectory_jump_after_held_coordinate():
    # planar: ry is omitted in the transport phase of a variant, so it holds; x jumps instead
    data = raw("planar_two_arm")
    data["phases"][1]["trajectory"]["x"] = {"kind": "linear", "start": 0.45, "end": 0.6}
    rejects(data, "phases[1].trajectory.x", "expected the object pose to start where phase 'gripping' ends")


def test_coordinate_not_in_space_trajectory():
    data = raw("planar_two_arm")
    data["phases"][0]["trajectory"]["y"] = 0.0
    rejects(data, "phases[0].trajectory.y", r"coordinate 'y' does not exist in this space; expected one of \['x', 'z', 'ry'\]")


def test_coordinate_not_in_space_force():
    data = raw("book_linear")
    data["phases"][1]["forces"]["arm2"]["x"] = 1.0
    rejects(data, "phases[1].forces.arm2.x", r"expected one of \['z'\]")


def test_follower_missing_from_forces():
    data = raw("spatial_three_arm")
    del data["phases"][0]["forces"]["arm3"]
    rejects(data, "phases[0].forces", "expected a force profile for every follower, 'arm3' is missing")


def test_leader_listed_in_forces():
    data = raw("book_linear")
    data["phases"][1]["forces"]["arm1"] = {"z": 10.0}
    rejects(data, "phases[1].forces.arm1", "not a follower: the leader's force follows from the conditions")


def test_unknown_node_in_forces():
    data = raw("book_linear")
    data["phases"][1]["forces"]["arm9"] = {"z": 10.0}
    rejects(data, "phases[1].forces.arm9", r"expected one of the followers \['arm2'\]")


def test_unknown_force_frame():
    data = raw("planar_two_arm")
    data["phases"][0]["forces"]["arm2"]["frame"] = "tool"
    rejects(data, "phases[0].forces.arm2.frame", "'world' or 'object'")


def test_coordinated_forces_in_gripping_phase():
    data = raw("book_linear")
    data["phases"][0]["forces"] = "coordinated"
    rejects(data, "phases[0].forces", "expected explicit forces in gripping phases")


def test_coordinated_forces_in_first_phase_even_if_motion():
    data = raw("spatial_three_arm")
    data["phases"] = data["phases"][1:]
    rejects(data, "phases[0].forces", "'coordinated' follower forces come from the end-of-gripping state")


# --------------------------------------------------------------------------------- profiles

@pytest.mark.parametrize("end", [-40.0, -30.0, 100.0])
def test_exponential_ratio_not_above_two(end):
    data = raw("book_linear")
    data["phases"][0]["forces"]["arm2"]["z"]["end"] = end
    err = rejects(data, "phases[0].forces.arm2.z", r"expected end/base > 2 \(eq\. \(268\) needs Fs/F0 > 2")
    assert "coordinated" not in str(err)


def test_exponential_zero_base():
    data = raw("book_linear")
    data["phases"][0]["forces"]["arm2"]["z"]["base"] = 0.0
    rejects(data, "phases[0].forces.arm2.z", "expected end/base > 2")


@pytest.mark.parametrize("period", [0.0, -0.5])
def test_sine_period_not_positive(period):
    data = raw("book_linear")
    data["phases"][2]["trajectory"]["z"]["period"] = period
    rejects(data, "phases[2].trajectory.z.period", "greater than 0")


def _table_spec(tmp_path, file="force.csv", column="f", t=(2.0, 4.0)):
    times = np.linspace(t[0], t[1], 21)
    (tmp_path / "force.csv").write_text(
        "t,f\n" + "".join(f"{a:.6f},{-100 + 10 * np.sin(2 * np.pi * (a - 2) / 0.5):.9f}\n" for a in times)
    )
    data = raw("book_linear")
    data["phases"][2]["forces"]["arm2"]["z"] = {"kind": "table", "file": file, "column": column}
    for c in data["contacts"]:  # parsed relative to tmp_path, where the URDFs are not
        c.pop("arm", None)
    return data


def test_table_profile_loads(tmp_path):
    spec = parse(_table_spec(tmp_path), base_dir=tmp_path)
    assert spec.phases[2].forces["arm2"].z.kind == "table"
    before = spec.hash
    (tmp_path / "force.csv").write_text((tmp_path / "force.csv").read_text().replace("-100", "-101", 1))
    assert spec.hash != before  # the table's bytes are part of the hash


def test_table_profile_missing_file(tmp_path):
    rejects(_table_spec(tmp_path, file="other.csv"), "phases[2].forces.arm2.z", "expected an existing table file, .*other.csv", tmp_path)


def test_table_profile_missing_column(tmp_path):
    rejects(_table_spec(tmp_path, column="F"), "phases[2].forces.arm2.z", r"expected a column 'F' in table file 'force.csv'", tmp_path)


def test_table_profile_not_covering_phase(tmp_path):
    rejects(_table_spec(tmp_path, t=(2.0, 3.5)), "phases[2].forces.arm2.z", r"expected table 'force.csv' to cover the phase \[2, 4\] s, it covers \[2, 3.5\] s", tmp_path)


def test_table_profile_too_few_rows(tmp_path):
    (tmp_path / "short.csv").write_text("t,f\n2,1\n3,1\n4,1\n")
    data = raw("book_linear")
    data["phases"][2]["forces"]["arm2"]["z"] = {"kind": "table", "file": "short.csv", "column": "f"}
    rejects(data, "phases[2].forces.arm2.z", "expected >= 4 rows", tmp_path)


def test_collocation_option_out_of_range():
    data = raw("book_linear")
    data["collocation"] = {"degree": 0}
    rejects(data, "collocation.degree", "greater than or equal to 1")


# -------------------------------------------------------------------------- property tests

_finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    mass=st.floats(min_value=0.1, max_value=100.0),
    z0=st.floats(min_value=-1.0, max_value=1.0),
    f0=st.floats(min_value=-50.0, max_value=-1.0),
    ratio=st.floats(min_value=2.01, max_value=20.0),
    amp=_finite,
)
def test_round_trip_property(mass, z0, f0, ratio, amp):
    """Changing the book example's numbers keeps model_dump → parse the identity."""
    data = copy.deepcopy(_BOOK)
    data["object"]["mass"] = mass
    data["object"]["pose"] = [z0]
    data["phases"][0]["trajectory"] = {"z": z0}
    data["phases"][0]["forces"]["arm2"]["z"] = {"kind": "exponential", "base": f0, "end": f0 * ratio}
    data["phases"][1]["trajectory"]["z"] = {"kind": "smoothstep", "start": z0, "end": z0 + 0.1}
    data["phases"][1]["forces"]["arm2"]["z"] = f0 * ratio
    data["phases"][2]["trajectory"]["z"]["offset"] = z0 + 0.1
    data["phases"][2]["forces"]["arm2"]["z"] = {"kind": "sine", "offset": f0 * ratio, "amplitude": amp, "period": 0.5}
    data["contacts"] = [{k: v for k, v in c.items() if k != "pose"} for c in data["contacts"]]  # derived from the offsets
    spec = parse(data, base_dir=MODELS)
    assert parse(spec.model_dump(), base_dir=MODELS) == spec


_BOOK = raw("book_linear")


# ------------------------------------------------------------------------------------ docs

def _doc_yaml_blocks():
    text = (MODELS.parent / "docs" / "spec.md").read_text()
    return [yaml.safe_load(b) for b in re.findall(r"```yaml\n(.*?)```", text, flags=re.S)]


def test_docs_book_example_is_the_shipped_file():
    blocks = [b for b in _doc_yaml_blocks() if isinstance(b, dict) and b.get("name") == "book_linear"]
    assert blocks == [raw("book_linear")]


def test_docs_matrix_example_is_the_book_system():
    elastic = next(b["elastic"] for b in _doc_yaml_blocks() if b.get("elastic", {}).get("kind") == "matrix")
    data = raw("book_linear")
    data["elastic"] = elastic
    spec = parse(data, base_dir=MODELS)
    assert spec.elastic.K == book_matrix()["elastic"]["K"]
    assert spec.elastic.D == book_matrix()["elastic"]["D"]


def test_spec_layer_imports_no_method_and_no_bridge_without_arms(tmp_path):
    """Loading a spec without arms needs neither the collocation package nor the compiled bridge."""
    import subprocess
    import sys

    data = raw("book_linear")
    for c in data["contacts"]:
        del c["arm"]
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    code = ("import sys, ocp.spec; ocp.spec.load(sys.argv[1]); "
            "print(sorted(m for m in sys.modules if m.startswith(('ocp.methods.collocation', 'ocp.arms.bridge', 'ocp._pinbridge', 'ocp.methods.book'))))")
    root = Path(__file__).resolve().parents[2]
    p = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120,
                       env={**__import__("os").environ, "PYTHONPATH": str(root)})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_the_spec_package_modules_never_import_its_front():
    """ocp.spec (load, the public names) sits on top of its own package: the modules below it
    (models, checks, signals, the linear K) never import ``ocp.spec`` itself, nor a method."""
    import ast

    root = Path(__file__).resolve().parents[2] / "ocp" / "spec"
    mods = sorted(f for f in root.glob("*.py") if f.name != "__init__.py")
    assert {"model.py", "checks.py", "trajectory.py", "linear.py"} <= {f.name for f in mods}
    for f in mods:
        deps = {n.module for n in ast.walk(ast.parse(f.read_text())) if isinstance(n, ast.ImportFrom) and n.module}
        assert "ocp.spec" not in deps and not any(d.startswith("ocp.methods") for d in deps), (f.name, deps)


@pytest.mark.parametrize("text, value", [
    ("1e3", 1000.0), ("20.0e3", 20000.0), ("-.5", -0.5), ("+3", 3), ("0", 0), ("1.", 1.0), ("true", True), ("False", False),
    ("yes", "yes"), ("no", "no"), ("on", "on"), ("off", "off"), ("y", "y"), ("1:30", "1:30"), ("0123", "0123"),
    ("0x1f", "0x1f"), ("1_000", "1_000"), ("2024-01-01", "2024-01-01"), ("~", None), ("null", None),
])
def test_strict_reader_uses_yaml_1_2_scalars(text, value):
    from ocp.core.yamlio import loads

    got = loads(f"a: {text}\n")["a"]
    assert got == value and type(got) is type(value)


def test_strict_reader_keeps_nan_and_inf_for_the_models_to_refuse():
    import math

    from ocp.core.yamlio import loads

    d = loads("a: .nan\nb: -.inf\n")
    assert math.isnan(d["a"]) and d["b"] == -math.inf


def test_with_collocation_revalidates_the_whole_spec():
    from ocp.spec import with_collocation

    spec = load(MODELS / "book_linear.yaml")
    lm = with_collocation(spec, solver_options={"ipopt.hessian_approximation": "limited-memory"}, intervals=100)
    assert lm.collocation.solver_options == {"ipopt.hessian_approximation": "limited-memory"}
    assert lm.collocation.intervals == 100 and lm.hash != spec.hash
    both = with_collocation(lm, solver_options={"ipopt.mu_strategy": "adaptive"})
    assert both.collocation.solver_options == {"ipopt.hessian_approximation": "limited-memory", "ipopt.mu_strategy": "adaptive"}
    with pytest.raises(SpecError, match=r"^collocation\.solver_options\.ipopt\.hsllib: not an allowed ipopt option"):
        with_collocation(spec, solver_options={"ipopt.hsllib": "/tmp/libhsl.so"})
    with pytest.raises(SpecError, match=r"^collocation\.solver_options\.ipopt\.hessian_approximation: expected an option of the solver in use"):
        with_collocation(both, solver="fatrop")  # the spec's ipopt options do not pass to another solver
    with pytest.raises(SpecError, match=r"^collocation\.intervals: expected a problem that fits the memory budget"):
        with_collocation(spec, intervals=10**9)
    assert with_collocation(spec) == spec


# ------------------------------------------------------------------ the spec's name, long integers

@pytest.mark.parametrize("name", ["Bras ü — démo, 2 arms (v1.2)", "x<!--<script>", "a" * 200, "日本語"])
def test_spec_name_is_free_printable_text(name):
    data = raw("book_linear")
    data["name"] = name
    assert parse(data, MODELS).name == name


@pytest.mark.parametrize("name, shown", [("x\x1b[2J", "\\x1b"), ("ok\rfake", "\\r"), ("abc\u202edcba", "\\u202e"),
                                         ("a\u2028b", "\\u2028"), ("zero\u200bwidth", "\\u200b"), ("tab\there", "\\t")])
def test_spec_name_with_a_control_or_bidi_character_is_refused_and_shown_escaped(name, shown):
    data = raw("book_linear")
    data["name"] = name
    with pytest.raises(SpecError) as info:
        parse(data, MODELS)
    assert info.value.path == "name" and "printable" in str(info.value) and shown in str(info.value)


def test_an_integer_of_thousands_of_digits_is_a_spec_error_at_its_path():
    from ocp.core.yamlio import MAX_INT_DIGITS, loads

    assert loads("a: " + "9" * MAX_INT_DIGITS)["a"] == int("9" * MAX_INT_DIGITS)
    for text, path in (("a: " + "9" * 5000, "a"), ("b: [1, -" + "1" * 5000 + "]", "b[1]"),
                       ("c:\n  ? " + "7" * 5000 + "\n  : 1\n", "c." + "7" * 5000)):  # an explicit key
        with pytest.raises(SpecError, match="at most 400 digits") as info:
            loads(text)
        assert info.value.path == path


def test_max_iter_is_a_c_int():
    data = raw("book_linear")
    data["collocation"] = {"max_iter": 2**31 - 1}
    assert parse(data, MODELS).collocation.max_iter == 2**31 - 1
    data["collocation"] = {"max_iter": 2**31}
    with pytest.raises(SpecError) as info:
        parse(data, MODELS)
    assert info.value.path == "collocation.max_iter" and "2147483647" in str(info.value)
