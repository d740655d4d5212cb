"""The pieces of the topic inspector (topics): a message as plain data, and the rate
figures of a topic's arrival times."""

import pytest
import yaml

from formation_tools.topics import message_to_plain, rate_figures
from formation_common.codecs import odometry


def test_inspector_pieces():
    plain = message_to_plain(odometry(1.5, '/robot_2', 1.0, 2.0, 0.0, 0.5, 0.1))
    assert plain['header']['stamp'] == {'sec': 1, 'nanosec': 500_000_000}
    assert plain['child_frame_id'] == 'robot_2/base_link'
    assert len(plain['pose']['covariance']) == 36
    yaml.safe_dump(plain)
    rate, low, high, std, n = rate_figures([0.0, 0.1, 0.2, 0.3, 0.5])
    assert (rate, low, high, n) == (pytest.approx(8.0), pytest.approx(0.1), pytest.approx(0.2), 4)
    assert rate_figures([1.0]) is None
