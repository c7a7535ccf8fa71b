"""Scenario files: the three shipped files load; bad files fail with file, field and rule in the message."""

import re

import pytest

from models.ucav import ScenarioError, load_scenario

FILES = ("offline_case1.toml", "offline_case2.toml", "formation3.toml")


@pytest.mark.parametrize("name", FILES)
def test_shipped_scenarios_load(scenario_dir, name):
    s = load_scenario(scenario_dir / name)
    assert s.model.module == "models.ucav"
    assert sum(v.role == "leader" for v in s.vehicles) == 1


def test_case_contents_follow_the_paper(scenario_dir):
    c1 = load_scenario(scenario_dir / "offline_case1.toml")
    c2 = load_scenario(scenario_dir / "offline_case2.toml")
    f3 = load_scenario(scenario_dir / "formation3.toml")
    assert [(t.type, t.position_km) for t in c1.threats] == [  # paper Table 1
        ("Radar-A", (5, 5)),
        ("SAM-A", (4, 10)),
        ("Radar-B", (10, 20)),
        ("Radar-B", (15, 10)),
        ("SAM-B", (17, 17)),
        ("SAM-B", (23, 15)),
    ]
    assert [(t.type, t.position_km) for t in c2.threats[6:]] == [("SAM-A", (8.5, 8.5)), ("SAM-B", (19, 21))]
    assert [t.position_km for t in c2.targets] == [(15, 23, 0), (20, 18, 0)]
    assert [e.vehicle for e in c1.release_events()] == ["leader"]
    assert [e.vehicle for e in c2.release_events()] == ["leader", "follower"]
    assert len(f3.vehicles) == 3 and len(f3.release_events()) == 2
    lead = c1.vehicle("leader").start  # paper Table 3
    assert (lead.x_km, lead.y_km, lead.z_km, lead.v_m_s, lead.psi_deg, lead.m_kg) == (0, 1, 1.8, 250, 60, 15680)


def _write(tmp_path, scenario_dir, old, new, name="offline_case1.toml"):
    text = (scenario_dir / name).read_text()
    assert old in text, old
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def _error(path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return str(info.value)


def test_unknown_key_names_file_field_and_allowed_keys(tmp_path, scenario_dir):
    path = _write(tmp_path, scenario_dir, "v_m_s = 250.0", "v_m_s = 250.0\nspeed_kts = 400")
    msg = _error(path)
    assert str(path) in msg
    assert "vehicles[0].start.speed_kts" in msg and "unknown key" in msg
    assert "allowed keys" in msg and "v_m_s" in msg


def test_unknown_top_level_table(tmp_path, scenario_dir):
    msg = _error(_write(tmp_path, scenario_dir, "[weights]", "[weight]"))
    assert "weight:" in msg and "unknown key" in msg and "weights" in msg


def test_out_of_range_value_names_the_allowed_range(tmp_path, scenario_dir):
    msg = _error(_write(tmp_path, scenario_dir, "v_m_s = 250.0", "v_m_s = 700.0"))
    assert "bad.toml" in msg and "vehicles[0].start.v_m_s" in msg
    assert ">= 82.0" in msg and "<= 590.0" in msg and "700" in msg


def test_missing_field_is_named(tmp_path, scenario_dir):
    msg = _error(_write(tmp_path, scenario_dir, 'role = "follower"\n', ""))
    assert "vehicles[1].role" in msg and "missing" in msg


def test_wrong_type_is_named(tmp_path, scenario_dir):
    msg = _error(_write(tmp_path, scenario_dir, "intervals = 8", 'intervals = "eight"'))
    assert "mesh.intervals" in msg


def test_not_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("title = \n")
    assert "not valid TOML" in _error(path) and "broken.toml" in _error(path)


def test_start_inside_a_threat_zone_is_refused(tmp_path, scenario_dir):
    # move Threat-1 (Radar-A, 5 km hemisphere) onto the leader's start
    msg = _error(_write(tmp_path, scenario_dir, "position_km = [5.0, 5.0]", "position_km = [1.0, 2.0]"))
    assert "vehicles[0].start" in msg and "inside the zone of Threat-1" in msg


def test_target_inside_a_threat_zone_is_refused(tmp_path, scenario_dir):
    msg = _error(_write(tmp_path, scenario_dir, "position_km = [20.0, 20.0, 0.0]", "position_km = [17.5, 17.0, 0.0]"))
    assert "targets[0].position_km" in msg and "Threat-5" in msg


def test_initial_state_outside_the_envelope_is_refused(tmp_path, scenario_dir):
    msg = _error(_write(tmp_path, scenario_dir, "z_km = 1.8", "z_km = 0.1"))
    assert "vehicles[0].start.z_km" in msg and "flight envelope" in msg and "H_safe" in msg
    # 590 m/s at 300 m: q = 206 kPa > q_max = 90 kPa
    msg = _error(_write(tmp_path, scenario_dir, "z_km = 2.5\nv_m_s = 210.0", "z_km = 0.3\nv_m_s = 580.0"))
    assert "vehicles[1].start.v_m_s" in msg and "dynamic pressure" in msg


def test_members_closer_than_r_safe_are_refused(tmp_path, scenario_dir):
    text = "x_km = 0.0\ny_km = 0.0\nz_km = 2.5"
    msg = _error(_write(tmp_path, scenario_dir, text, "x_km = 0.0\ny_km = 0.8\nz_km = 2.0"))
    assert "vehicles[1].start" in msg and "R_safe" in msg


def test_references_and_weights_are_checked(tmp_path, scenario_dir):
    assert "unknown target 'target-9'" in _error(
        _write(tmp_path, scenario_dir, 'target = "target-1"', 'target = "target-9"')
    )
    assert "unknown threat type 'SAM-C'" in _error(_write(tmp_path, scenario_dir, 'type = "SAM-B"', 'type = "SAM-C"'))
    msg = _error(_write(tmp_path, scenario_dir, "time = 0.25", "time = 0.5"))
    assert "weights" in msg and re.search(r"sum to 1\.25", msg)
    msg = _error(_write(tmp_path, scenario_dir, 'role = "follower"', 'role = "leader"'))
    assert "exactly one vehicle" in msg


def test_threat_type_fields_can_be_overridden(tmp_path, scenario_dir):
    path = _write(tmp_path, scenario_dir, "[formation]", '[threat_types."SAM-B"]\nzone_radius_km = 2.1\n\n[formation]')
    s = load_scenario(path)
    assert s.threat_types["SAM-B"].zone_radius_km == 2.1
    assert s.threat_types["SAM-B"].kind == "sam"  # other fields keep their defaults


@pytest.mark.parametrize(
    "old, new, field",
    [
        ("z_km = 1.8", 'z_km = "1.8"', "vehicles[0].start.z_km"),
        ("final_time_s = [60.0, 200.0]", 'final_time_s = [60.0, "200"]', "mission.final_time_s"),
    ],
)
def test_quoted_numbers_are_refused(tmp_path, scenario_dir, old, new, field):
    msg = _error(_write(tmp_path, scenario_dir, old, new))
    assert field in msg and "needs a number" in msg and "remove the quotes" in msg


def test_names_may_still_be_strings(scenario_dir):
    s = load_scenario(scenario_dir / "offline_case1.toml")
    assert s.vehicles[0].name == "leader" and isinstance(s.vehicles[0].target, str)
