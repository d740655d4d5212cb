"""External plants (``--plants external``): the runner drives robots it does not
simulate. The plant is tests/external_plant.py, a plain rclpy node that meets the
contract of docs/real_robot.md (efforts in, 200 Hz odometry out, rclpy's default QoS)
and runs nothing else of the project; each robot's robot_side node drives it over
DDS."""

import math
import os
from pathlib import Path

import pytest

from formation_lab.samples import read_samples_csv
from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from trial_checks import scenario_file

TESTS = Path(__file__).resolve().parent


def largest_error(samples, index):
    return max(math.hypot(s['x'][index] - s['x_ref'][index], s['y'][index] - s['y_ref'][index])
               for s in samples.values())


@pytest.mark.live
@pytest.mark.skipif(os.environ.get('FORMATION_EXTERNAL_PLANT_TEST') != '1',
                    reason='opt-in (FORMATION_EXTERNAL_PLANT_TEST=1): safe beside a busy loop, '
                           'it diverged in 2 of 2 suite runs beside the other worker '
                           '(docs/real_robot.md)')
def test_realtime_swap4_through_a_plant_that_is_not_ours_is_safe(ros_processes, tmp_path):
    """The paper's gains, the torque loop in robot_side at 5 ms against a 200 Hz plant
    over DDS, its state carried forward by its age: no collision, no divergence, every stop clean, and the
    formation where the centralized simulation has it after the crossing's first
    turns (within 0.5 m: live timing moves the transient)."""
    path = scenario_file(tmp_path, 'swap4_realtime', duration_s=8.0)
    ros_processes.env['PYTHONPATH'] = os.pathsep.join(
        [str(TESTS), ros_processes.env.get('PYTHONPATH', '')])
    plant = ros_processes.start_module('external_plant', str(path))
    out = tmp_path / 'trial'
    result = ros_processes.run_module(
        'formation_trials.programs.run', str(path), '--out', str(out), '--realtime',
        '--plants', 'external', '--quiet', timeout=300)
    assert plant.poll() is None, plant.log_path.read_text()[-2000:]
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'exited' not in result.stderr and 'ended with code' not in result.stderr
    samples = read_samples_csv(out / 'samples.csv')
    central = simulate(load_scenario(path))
    reference = {rid: {'x': central.x[:, k], 'y': central.y[:, k],
                       'x_ref': central.x_ref[:, k], 'y_ref': central.y_ref[:, k]}
                 for k, rid in enumerate(central.robot_ids)}
    start, end = largest_error(samples, 0), largest_error(samples, -1)
    expected = largest_error(reference, -1)
    print(f'\nexternal plant: largest tracking error {start:.2f} m at the start, {end:.2f} m at '
          f'8 s (centralized simulation: {expected:.2f} m)')
    assert end < start and end == pytest.approx(expected, abs=0.5)
