"""Every rule of the instance contract, each with the message it gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import InstanceError, parse_instance, read_instance
from planner.siting.io import parse_siting
from tests.planner.conftest import tiny_dict


def problems(data: object) -> str:
    with pytest.raises(InstanceError) as info:
        parse_instance(data)
    return "\n".join(info.value.problems)


def test_tiny_instance_parses_with_towers_first() -> None:
    """A valid instance builds node arrays with towers first, then hangars, and a distance matrix."""
    inst = parse_instance(tiny_dict())
    assert inst.tower_ids == ("a", "b", "c") and inst.hangar_ids == ("H1", "H2")
    assert inst.dist[0, 3] == pytest.approx(100.0) and inst.start == 0
    assert inst.uav.usable_s == pytest.approx(200.0)


def test_unknown_key_is_rejected_naming_the_item() -> None:
    """An unknown key inside a tower names the tower's id and the key."""
    data = tiny_dict()
    data["towers"][1]["colour"] = "red"
    msg = problems(data)
    assert "tower 'b'" in msg and "colour" in msg


def test_unknown_top_level_key_is_rejected() -> None:
    """An unknown top-level key is named."""
    data = tiny_dict()
    data["wind"] = 3
    assert "wind" in problems(data)


def test_duplicate_ids_are_rejected() -> None:
    """Two towers with one id, and a tower sharing a hangar's id, are both reported."""
    data = tiny_dict()
    data["towers"][2]["id"] = "a"
    data["towers"][1]["id"] = "H2"
    msg = problems(data)
    assert "tower 'a': duplicate id" in msg and "id 'H2' is used by a tower and a hangar" in msg


def test_missing_fields_are_rejected() -> None:
    """A tower without risk and a UAV without endurance are named."""
    data = tiny_dict()
    del data["towers"][0]["risk"]
    del data["uav"]["endurance_s"]
    msg = problems(data)
    assert "tower 'a': risk: Field required" in msg and "uav.endurance_s: Field required" in msg


def test_missing_start_hangar_is_rejected() -> None:
    """The start hangar is required and must be one of the hangars."""
    data = tiny_dict()
    del data["start_hangar"]
    assert "start_hangar: Field required" in problems(data)
    data["start_hangar"] = "H9"
    assert "start_hangar 'H9' is not a hangar" in problems(data)


def test_every_problem_is_listed_at_once() -> None:
    """A risk of 1.7 does not hide a duplicate id, an unknown start hangar or a misplaced coordinate: one
    error lists each of them, in the siting reader too (towers only, its hangars are replaced)."""
    data = tiny_dict()
    data["towers"][0]["risk"] = 1.7
    data["towers"][2]["id"] = "b"
    data["towers"][1]["lat"] = 10.0
    data["start_hangar"] = "H9"
    assert problems(data).splitlines() == [
        "tower 'a': risk: Input should be less than or equal to 1",
        "tower 'b': lat not allowed with crs local",
        "tower 'b': duplicate id",
        "start_hangar 'H9' is not a hangar of this instance",
    ]
    with pytest.raises(InstanceError) as info:
        parse_siting(data)
    assert info.value.problems == problems(data).splitlines()[:3]


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_non_finite_numbers_are_rejected(value: float) -> None:
    """Infinite and NaN coordinates are refused, naming the tower."""
    data = tiny_dict()
    data["towers"][2]["x"] = value
    assert "tower 'c': x: Input should be a finite number" in problems(data)


@pytest.mark.parametrize(
    ("path", "value", "expect"),
    [
        (("towers", 0, "risk"), 0.0, "tower 'a': risk: Input should be greater than 0"),
        (("towers", 0, "risk"), 1.5, "tower 'a': risk: Input should be less than or equal to 1"),
        (("towers", 1, "inspect_s"), -1, "tower 'b': inspect_s: Input should be greater than or equal to 0"),
        (("hangars", 1, "max_departures"), 0, "hangar 'H2': max_departures: Input should be greater"),
        (("uav", "cruise_speed_mps"), 0, "uav.cruise_speed_mps: Input should be greater than 0"),
        (("uav", "reserve_fraction"), 1.0, "uav.reserve_fraction: Input should be less than 1"),
        (("uav", "max_towers_per_sortie"), 0, "uav.max_towers_per_sortie: Input should be greater"),
    ],
)
def test_out_of_range_values_are_rejected(path: tuple, value: float, expect: str) -> None:
    """Each range rule names the item and the field."""
    data = tiny_dict()
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    assert expect in problems(data)


def test_coordinates_must_match_the_crs() -> None:
    """Local instances need x, y; WGS84 instances need lat, lon and refuse x, y."""
    data = tiny_dict()
    del data["hangars"][0]["y"]
    assert "hangar 'H1': missing y (crs is local)" in problems(data)
    data = tiny_dict()
    data["crs"] = "wgs84"
    msg = problems(data)
    assert "tower 'a': missing lat, lon (crs is wgs84)" in msg and "x, y not allowed with crs wgs84" in msg


def test_latitude_out_of_range_is_rejected() -> None:
    """A latitude beyond 90 degrees names the hangar."""
    data = {
        **tiny_dict(),
        "crs": "wgs84",
        "towers": [{"id": "t", "lat": 10.0, "lon": 10.0, "risk": 0.5}],
        "hangars": [{"id": "H1", "lat": 95.0, "lon": 10.0}],
    }
    assert "hangar 'H1': lat: Input should be less than or equal to 90" in problems(data)


def test_wgs84_is_projected_to_metres() -> None:
    """Two points 0.01 degrees of latitude apart are about 1106 m apart after projection."""
    data = {
        **tiny_dict(),
        "crs": "wgs84",
        "towers": [{"id": "t", "lat": 38.01, "lon": -3.0, "risk": 0.5, "inspect_s": 10}],
        "hangars": [{"id": "H1", "lat": 38.0, "lon": -3.0}],
        "uav": {"cruise_speed_mps": 20.0, "endurance_s": 2280.0, "reserve_fraction": 0.2},
    }
    inst = parse_instance(data)
    assert inst.dist[0, 1] == pytest.approx(1110.0, rel=0.01)
    assert inst.origin_lat_lon is not None


def test_unservable_tower_still_parses() -> None:
    """Only structure is validated: a tower beyond every hangar's reach parses (`planner.bounds` says why
    it cannot be planned)."""
    data = tiny_dict()
    data["towers"][2]["x"] = 5000.0
    assert parse_instance(data).xy[2, 0] == 5000.0


def test_empty_lists_and_wrong_types_are_rejected() -> None:
    """No towers, and a non-object instance, are refused with a message."""
    data = tiny_dict()
    data["towers"] = []
    assert "towers: List should have at least 1 item" in problems(data)
    assert "Input should be a valid dictionary" in problems([1, 2])


def test_read_instance_reports_bad_json(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A file that is not JSON is named in the error."""
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InstanceError, match=r"bad\.json: not valid JSON"):
        read_instance(bad)


def test_paper20_matches_the_paper(paper20) -> None:  # type: ignore[no-untyped-def]
    """paper20 holds Table 3/4 in metres with the section II UAV and departure limits."""
    assert paper20.num_towers == 20 and paper20.hangar_ids == ("I", "II", "III")
    assert np.allclose(paper20.xy[0], [500.0, 500.0]) and paper20.risk[3] == 0.99
    assert paper20.uav.endurance_s == 2280 and list(paper20.max_departures) == [4, 4, 4]
