"""``trial SCENARIO --out DIR [--realtime]``: one distributed trial, end to end.

Every node of the trial in its own process (or ``--processes``: several robots per
``trial_container``), configured, activated, followed and stopped; the outputs of
the centralized simulation written to DIR from what the nodes published, and every
topic recorded to ``DIR/bag``. The trial is :class:`formation_trials.trial.TrialRunner`;
this is only its command line.

``--hosts namespaces`` runs each robot's nodes on a host of their own (a Linux
network namespace; :mod:`formation_trials.hosts`), ``--discovery`` says how they find
each other.

``--plants external`` drives plants that are not the project's (a real robot's
ros2_control, another simulator): a ``robot_side`` node per robot instead of its
dynamics node; the runner waits for each robot's ``odom`` (docs/real_robot.md).

``--print-commands`` writes the params files into DIR as a run would and prints
the ``ros2 run`` and ``ros2 lifecycle set`` lines that start the same trial by hand
(:func:`formation_trials.processes.by_hand`), starting nothing.

Outputs follow :mod:`formation_trials.run_dirs` (a new or empty ``--out``, ``--force``
to replace a previous run, a fresh timestamped directory without ``--out``); the
trial's ROS_DOMAIN_ID follows :mod:`formation_trials.domains` (one trial per domain on
this machine).

The collision monitor (``formation_safety``) runs by default in realtime and not in
lockstep: a lockstep trial is deterministic and equals the centralized simulation,
which has no monitor; ``--collision-monitor`` adds it there too (a clean trial stays
equal), ``--no-collision-monitor`` leaves it out of a realtime one.

Exit status: 0 for a clean trial; 1 for a collision, a divergence or a robot stopped
by the collision monitor or the e-stop; 2 for a scenario that cannot be run, an
output directory that may not be written or a domain that may not be used; 3 when a
node could not start or be configured, a process died, or the lockstep exchange
stalled; 4 when, realtime, the machine could not keep real time (a controller below
``--rate-bound`` of its rate, or a robot's physics behind the wall clock, over
``--rate-window-s``: :mod:`formation_trials.realtime_watch`); 130 when interrupted.
"""

import argparse
import math
import sys
from pathlib import Path

from formation_common import names
from formation_common.executor import TEARDOWN_S, end_process, exit_after
from formation_lab.scenario import ScenarioError, load_scenario
from formation_trials.container import robot_id_list
from formation_trials.domains import DomainError, check_domain
from formation_trials.processes import by_hand, enclaves
from formation_trials.run_dirs import RunDirError, add_run_dir_arguments, prepare_run_dir
from formation_trials.exit_status import EXIT_OK, EXIT_SCENARIO
from formation_trials.hosts import DISCOVERY
from formation_trials.realtime_watch import RateBound
from formation_trials.trial import TrialRunner
from formation_safety.stops import DEFAULT_CLEARANCE_M, DEFAULT_ODOM_TIMEOUT_S, MonitorSettings


def _process_layout(text):
    if text in ('per-node', 'one'):
        return text
    try:
        robots = int(text)
    except ValueError:
        robots = 0
    if robots < 1:
        raise argparse.ArgumentTypeError(
            f'expected per-node, one or a number of robots >= 1, got {text!r}')
    return robots


def _number(low, strict):
    """An argparse type of a finite number >= ``low`` (> ``low`` if ``strict``)."""
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or value < low or (strict and value == low):
            raise argparse.ArgumentTypeError(
                f'expected a finite number {">" if strict else ">="} {low:g}, got {text[:20]!r}')
        return value
    return parse


def main(argv=None):
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='trial',
                                     description='Run one distributed formation trial.')
    parser.add_argument('scenario', type=Path)
    add_run_dir_arguments(parser)
    parser.add_argument('--realtime', action='store_true',
                        help='wall-clock timers instead of lockstep sim time')
    parser.add_argument('--delay-s', type=float, default=0.0,
                        help='radio delay of every link [s]')
    parser.add_argument('--loss', type=float, default=0.0, help='radio loss probability per link')
    parser.add_argument('--seed', type=int, default=0, help='seed of the radio loss draws')
    parser.add_argument('--domain-id',
                        help='ROS_DOMAIN_ID, 0-232 and not held by a trial running on this '
                             'machine (default: a free one drawn from 1-100)')
    parser.add_argument('--network', action='store_true',
                        help='discover across machines (default: this machine only)')
    parser.add_argument('--stall-timeout-s', type=float, default=10.0,
                        help='lockstep: wall seconds without a complete period before the '
                             'trial ends, naming the silent node (default 10)')
    parser.add_argument('--enclave-prefix',
                        help='SROS2: start each node with --enclave PREFIX/<namespace>/<node>')
    parser.add_argument('--print-enclaves', action='store_true',
                        help='print the enclave of every node of the trial (with '
                             '--enclave-prefix) and exit, for `ros2 security create_enclave`')
    parser.add_argument('--print-commands', action='store_true',
                        help='write the params files into --out as a run would, print the '
                             '`ros2 run` line of every process and the `ros2 lifecycle set` '
                             'lines that bring the trial up, and exit without starting anything')
    parser.add_argument('--processes', type=_process_layout, default='per-node',
                        help="per-node (default: every node its own process), one (every node "
                             "in one process) or K (K robots' nodes per process)")
    parser.add_argument('--remote-robots', type=robot_id_list, default=[], metavar='IDS',
                        help='comma-separated robots whose nodes run elsewhere (another '
                             'machine): waited for, driven and recorded, never started or '
                             'stopped')
    parser.add_argument('--plants', choices=names.PLANTS, default='sim',
                        help="who moves the robots: sim (the project's dynamics nodes) or "
                             "external (plants started elsewhere, a real robot's ros2_control "
                             'or another simulator: the runner starts a robot_side node per '
                             "robot and waits for each robot's odom; realtime, torque loop at "
                             'the robot; docs/real_robot.md)')
    parser.add_argument('--hosts', choices=('one', 'namespaces'), default='one',
                        help='one (default: every node on this host) or namespaces (each '
                             "robot's nodes on a host of their own, a Linux network namespace "
                             'linked to the shared nodes by a bridge, over UDP; needs root; '
                             'docs/running.md)')
    parser.add_argument('--discovery', choices=DISCOVERY, default='multicast',
                        help='with --hosts namespaces: multicast on the bridge (default) or '
                             'the Fast DDS discovery server on the shared host')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')
    parser.add_argument('--no-bag', action='store_true',
                        help='do not record the trial to DIR/bag')
    parser.add_argument('--markers', action='store_true',
                        help='publish /trial/markers (MarkerArray) for RViz or Foxglove')
    parser.add_argument('--collision-monitor', action=argparse.BooleanOptionalAction,
                        help='start the collision monitor, which stops robots that come too '
                             'close or whose odometry stops (default: on in realtime, off '
                             'in lockstep)')
    parser.add_argument('--monitor-clearance-m', type=_number(0.0, False),
                        default=DEFAULT_CLEARANCE_M,
                        help='the monitor stops a pair whose clearance between safety '
                             f'circles falls below this (default {DEFAULT_CLEARANCE_M:g} m)')
    parser.add_argument('--monitor-timeout-s', type=_number(0.0, True),
                        default=DEFAULT_ODOM_TIMEOUT_S,
                        help='the monitor stops a robot whose odometry has not come for this '
                             f'long (default {DEFAULT_ODOM_TIMEOUT_S:g} s)')
    parser.add_argument('--rate-bound', type=_number(0.0, True), default=RateBound.fraction,
                        help='realtime: end the trial (exit 4) once a controller runs the law '
                             'below this fraction of its rate, or a robot\'s physics falls '
                             'behind the wall clock by more than (1 - it) of the window '
                             f'(default {RateBound.fraction:g})')
    parser.add_argument('--rate-window-s', type=_number(0.0, True), default=RateBound.window_s,
                        help='realtime: over how long the rate bound is judged '
                             f'(default {RateBound.window_s:g} s)')
    args = parser.parse_args(argv)
    try:
        rate_bound = RateBound(args.rate_bound, args.rate_window_s)
    except ValueError as err:
        parser.error(str(err))
    monitor = args.realtime if args.collision_monitor is None else args.collision_monitor
    try:
        domain_id = None if args.domain_id is None else check_domain(args.domain_id)
        out = args.out
        if not args.print_enclaves:
            out = prepare_run_dir(args.out, scenario_name=load_scenario(args.scenario).name,
                                  root=Path('out'), force=args.force)
        runner = TrialRunner(args.scenario, out, 'realtime' if args.realtime else 'lockstep',
                             relay={'delay_s': args.delay_s, 'loss_probability': args.loss,
                                    'seed': args.seed},
                             domain_id=domain_id, network=args.network,
                             stall_timeout_s=args.stall_timeout_s, progress=not args.quiet,
                             processes=args.processes, remote_robots=args.remote_robots,
                             enclave_prefix=args.enclave_prefix, record=not args.no_bag,
                             markers=args.markers, plants=args.plants,
                             collision_monitor=monitor and MonitorSettings(
                                 args.monitor_clearance_m, args.monitor_timeout_s),
                             rate_bound=rate_bound,
                             hosts=args.discovery if args.hosts == 'namespaces' else None)
    except (ScenarioError, RunDirError, DomainError) as err:
        print(f'trial: {err}', file=sys.stderr)
        return EXIT_SCENARIO
    command_line = ['trial', *(argv if argv is not None else sys.argv[1:])]
    if args.print_enclaves:
        print('\n'.join(enclaves(args.enclave_prefix or '/formation', runner.nodes)))
        return EXIT_OK
    if args.print_commands:
        params_file = runner.write_params_files(command_line).resolve()
        print('\n'.join(by_hand(runner.nodes, params_file, args.enclave_prefix,
                                 args.remote_robots, args.network, domain_id,
                                 runner.scenario.robot_names)))
        return EXIT_OK
    status = runner.run(command_line=command_line)
    # Every output is written; the ROS teardown may deadlock (TrialRunner.close), and
    # the interpreter's finalization of what rclpy leaves hung processes: both are
    # bounded, and the process ends with the trial's status either way.
    exit_after(TEARDOWN_S, status)
    runner.close()
    end_process(status)


if __name__ == '__main__':
    sys.exit(main())
