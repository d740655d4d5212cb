"""baginfo: what a bag holds, in a few lines."""

from formation_tools.programs import baginfo


def test_baginfo_lists_topics_counts_and_scenario(simulated_bag, capsys):
    path, _, trace = simulated_bag
    assert baginfo.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert 'scenario: swap4, 4 robots, 1.0 s' in out
    assert any(line.split() == ['/robot_3/odom', 'nav_msgs/msg/Odometry', str(len(trace.t))]
               for line in out.splitlines())
    assert baginfo.main([str(path / 'absent')]) == 2
