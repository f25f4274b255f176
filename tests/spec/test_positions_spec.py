"""``phases[i].positions`` and ``object.support`` at load: every refusal names its YAML path."""
import copy

import pytest

from conftest import book_leader_data, spec_data
from ocp.errors import SpecError
from ocp.spec import parse
from ocp.spec.parameters import parameters_of
from closed_forms import MODELS

POS = {"z": {"kind": "smoothstep", "start": 0.25, "end": 0.245}}


def _grip(**phase) -> dict:
    d = spec_data("book_linear")
    d["phases"][0].update(phase)
    return d


def _refused(data: dict, path: str, *words: str) -> None:
    with pytest.raises(SpecError) as info:
        parse(data, MODELS)
    assert info.value.path == path, str(info.value)
    for w in words:
        assert w in str(info.value)


def test_a_coordinate_both_forced_and_positioned_is_refused():
    _refused(_grip(positions={"arm2": POS}), "phases[0].positions.arm2.z", "either a force or a position")


def test_positions_on_the_leader_the_object_or_an_unknown_contact_are_refused():
    _refused(_grip(forces={}, positions={"arm2": POS, "arm1": {"z": 0.15}}), "phases[0].positions.arm1",
             "followers only")
    _refused(_grip(forces={}, positions={"arm2": POS, "object": {"z": 0.2}}), "phases[0].positions.object",
             "trajectory")
    _refused(_grip(forces={}, positions={"arm3": POS}), "phases[0].positions.arm3", "one of the contacts")
    d = book_leader_data()
    d["phases"][0].update(forces={}, positions={"arm2": POS, "arm1": {"z": 0.15}})
    _refused(d, "phases[0].positions.arm1", "followers only")


def test_a_follower_without_force_or_position_is_still_refused():
    _refused(_grip(forces={}), "phases[0].forces", "every follower")


def test_a_supported_phase_under_object_conditions_needs_the_leaders_position():
    d = _grip(forces={}, positions={"arm2": POS})
    d["object"]["support"] = True
    _refused(d, "phases[0].positions", "leader", "support")


def test_a_support_needs_a_gripping_phase():
    d = spec_data("book_linear")
    d["object"]["support"] = True
    d["phases"] = [{**d["phases"][0], "kind": "motion"}]
    _refused(d, "object.support", "gripping")


def test_positions_and_support_leave_the_hash_of_specs_without_them_alone():
    plain = parse(spec_data("book_linear"), MODELS)
    dumped = plain.model_dump(mode="json", warnings=False)
    assert "support" not in dumped["object"] and all("positions" not in ph for ph in dumped["phases"])
    d = _grip(forces={}, positions={"arm2": POS})
    assert parse(copy.deepcopy(d), MODELS).hash != plain.hash


def test_the_positions_numbers_are_parameters_with_their_units():
    spec = parse(_grip(forces={}, positions={"arm2": POS}), MODELS)
    theta = parameters_of(spec, ["phases[0].positions.arm2.z.end"])
    assert theta.values.tolist() == [0.245] and theta.units == ("m",) and theta.items[0].kind == "signal"
    with pytest.raises(SpecError, match="positions.arm1 is not in the spec"):
        parameters_of(spec, ["phases[0].positions.arm1.z.end"])


def test_the_leaders_force_only_on_a_support_and_not_with_its_position():
    leader_force = {"arm1": {"z": 100.0}, "arm2": {"z": -50.0}}
    _refused(_grip(forces=leader_force), "phases[0].forces.arm1", "not a follower")
    d = _grip(forces=leader_force, positions={"arm1": {"z": 0.15}})
    d["object"]["support"] = True
    _refused(d, "phases[0].positions.arm1", "not both")
    d = _grip(forces=leader_force)
    d["object"]["support"] = True
    parse(d, MODELS)  # the leader's force alone: (218)


def test_an_object_frame_force_beside_positions_is_refused():
    d = spec_data("planar_two_arm")
    d["phases"][0]["forces"] = {"arm2": {"frame": "object", "ry": 0.0}}
    d["phases"][0]["positions"] = {"arm2": {"x": 0.65}}
    _refused(d, "phases[0].forces.arm2.frame", "frame: world")
