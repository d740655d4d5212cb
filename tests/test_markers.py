"""The live marker view (markers): safety circles, and links drawn only between robots
in range."""

from formation_lab.scenario import load_scenario
from formation_trials.markers import marker_array
from formation_common.codecs import stamp
from trial_checks import short_scenario


def test_markers_show_links_in_range_only(tmp_path):
    scenario = load_scenario(short_scenario(tmp_path))
    # Robots 1 and 2 are 5 m apart (Rc = 6 m: they hear each other), 3 and 4 far away.
    states = {1: (0.0, 0.0, 0.0), 2: (5.0, 0.0, 0.0), 3: (30.0, 0.0, 0.0), 4: (60.0, 0.0, 0.0)}
    markers = marker_array(scenario, states, scenario.reference.sample(0.0), stamp(0.0))
    by_ns = {}
    for m in markers.markers:
        by_ns.setdefault(m.ns, []).append(m)
    assert len(by_ns['safety_circle']) == 4
    assert by_ns['safety_circle'][0].scale.x == 2.0 * scenario.robots[0].safety_radius
    links = by_ns['links'][0].points
    assert len(links) == 4   # 1 -> 2 and 2 -> 1, two points each
    assert {(p.x, p.y) for p in links} == {(0.0, 0.0), (5.0, 0.0)}
    assert all(m.header.frame_id == 'map' for m in markers.markers)
