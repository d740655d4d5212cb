"""ROS parameters of every node of a trial, generated from a scenario file.

The runner writes them to ``params.yaml`` for the nodes it starts; users start nodes
by hand with the same file (``--ros-args --params-file params.yaml``), and the
lifecycle manager too, which reads there which nodes the trial has. Keys are
fully qualified (``/robot_1/formation_controller``): a bare node name is ignored for a
node in a namespace.

    python -m formation_trials.params SCENARIO [--mode lockstep|realtime] [--out FILE]
        [--[no-]collision-monitor] [--plants sim|external]
"""

import argparse
import sys
from pathlib import Path

import yaml

from formation_common import names
from formation_controller.baselines import baseline_parameters, baseline_type, is_baseline
from formation_controller.realization import ROBOT_LOOP_NAME, loop_config
from formation_lab.scenario import ScenarioError, load_scenario
from formation_safety.stops import MonitorSettings

MODES = ('lockstep', 'realtime')


def node_params(scenario, mode='lockstep', relay=None, stall_timeout_s=None, monitor=None,
                with_monitor=None, plants='sim'):
    """``{fully qualified node name: {parameter: value}}`` for one trial.

    Parameters
    ----------
    scenario : formation_lab.scenario.Scenario
    mode : {'lockstep', 'realtime'}
        Lockstep runs every node on ``/clock`` (``use_sim_time``).
    relay : dict, optional
        Extra parameters of the range relay (delay, loss, seed).
    stall_timeout_s : float, optional
        Lockstep: the clock owner's watchdog [s] (default: the node's own).
    monitor : formation_safety.stops.MonitorSettings, optional
        The collision monitor's thresholds (default: its own). Its parameters are in
        the file whether or not a trial starts it, so it can be started by hand too.
    with_monitor : bool, optional
        Whether the trial runs the collision monitor, so that the lifecycle manager
        (:func:`managed_nodes`) manages it (default: in realtime, as the runner).
    plants : {'sim', 'external'}
        Who moves the robots (:data:`formation_common.names.PLANTS`): each robot's
        dynamics node, or a plant that is not the project's, driven by each robot's
        ``robot_side`` node (:func:`plants_refusal`).

    Raises
    ------
    ValueError
        For an unknown mode, or plants the scenario cannot be run with.
    """
    if mode not in MODES:
        raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
    refused = plants_refusal(scenario, mode, plants)
    if refused:
        raise ValueError(refused)
    common = {'mode': mode, 'use_sim_time': mode == 'lockstep',
              'control_period_s': scenario.control_period_s}
    ids = [spec.id for spec in scenario.robots]
    robots = scenario.robot_names
    # The nodes outside the robots' namespaces reach into them.
    outside = {**common, names.ROBOT_NAMESPACE_PARAM: scenario.robot_namespace}
    # An external plant's odometry at the control rate, through its robot side.
    odometry = {names.ODOMETRY_TOPIC_PARAM: names.formation_odometry(plants).name}
    trajectory = {f'trajectory.{key}': _plain(value)
                  for key, value in scenario.reference_config.items()}
    out = {
        '/' + names.REFERENCE_GENERATOR_NODE: {**common, **trajectory},
        '/' + names.RELAY_NODE: {**outside, **odometry, 'robot_ids': ids,
                         'comm_radii_m': [spec.comm_radius for spec in scenario.robots],
                         **(relay or {})},
    }
    if mode == 'lockstep':
        clock = {**outside, 'robot_ids': ids, 'n_periods': scenario.n_periods}
        if stall_timeout_s is not None:
            clock['stall_timeout_s'] = float(stall_timeout_s)
        out['/' + names.CLOCK_NODE] = clock
    monitor = monitor or MonitorSettings()
    out['/' + names.COLLISION_MONITOR_NODE] = {
        **outside, 'robot_ids': ids,
        'safety_radii_m': [spec.safety_radius for spec in scenario.robots],
        'clearance_m': float(monitor.clearance_m), 'odom_timeout_s': float(monitor.odom_timeout_s)}
    gains = scenario.controller
    # The node declares the law's gains and every baseline's; a scenario sets its type's.
    if is_baseline(gains):
        law = {'controller.type': baseline_type(gains), **baseline_parameters(gains)}
    else:
        law = {'gains.k0': gains.k0, 'gains.k_phi': gains.k_phi,
               'gains.L_diag': list(gains.L_diag), 'gains.gamma_diag': list(gains.gamma_diag),
               'gains.p': gains.p}
    loop = scenario.torque_loop
    for spec in scenario.robots:
        phys = spec.physical
        others = [o for o in scenario.robots if o.id != spec.id]
        # An empty list has no parameter type: a robot alone keeps the default [-1].
        pairs = {'pairs.ids': [o.id for o in others],
                 'pairs.a_m': [scenario.pair(spec.id, o.id).a for o in others],
                 'pairs.b_m': [scenario.pair(spec.id, o.id).b for o in others]} if others else {}
        # With the torque loop at the robot, one loop step per physics substep.
        robot_loop = {'robot_loop.type': ROBOT_LOOP_NAME, **{
            f'robot_loop.{key}': value
            for key, value in loop_config(spec, gains, scenario.control_period_s).items()}
        } if loop.at_robot else {}
        if plants == 'external':
            # A trial's robot sides share the machine with every other node: at
            # SCHED_FIFO they took the CPU the relay and the controllers needed.
            out[robots.node(spec.id, names.ROBOT_SIDE_NODE)] = {
                **common, 'robot_id': spec.id, 'wheel_radius_m': phys.r,
                'half_axle_m': phys.b, 'thread_priority': 0, **robot_loop,
                **{key: value for key, value in pairs.items() if key != 'pairs.b_m'}}
        else:
            out[robots.node(spec.id, names.SIM_NODE)] = sim_params(
                scenario, spec, common, robot_loop, pairs)
        out[robots.node(spec.id, names.CONTROLLER_NODE)] = {
            **common, **odometry, 'robot_id': spec.id, 'offset_m': list(spec.offset),
            'wheel_radius_m': phys.r, 'half_axle_m': phys.b,
            **law,
            'theta_hat0': list(spec.theta_hat0), 'neighbour_hold_s': scenario.neighbour_hold_s,
            'comm_radius_m': spec.comm_radius,
            'neighbour_speed_bound_mps': scenario.neighbour_speed_bound_mps,
            'output': spec.output,
            'torque_loop.at': loop.at, 'neighbour_prediction': scenario.neighbour_prediction,
            **pairs,
        }
    if with_monitor is None:
        with_monitor = mode == 'realtime'
    out['/' + names.LIFECYCLE_MANAGER_NODE] = {
        names.MANAGER_NODE_NAMES_PARAM: managed_nodes(scenario, mode, with_monitor, plants),
        names.MANAGER_AUTOSTART_PARAM: False}
    return out


def sim_params(scenario, spec, common, robot_loop, pairs=None):
    """The parameters of robot ``spec``'s dynamics node (``common``: every node's;
    ``robot_loop``: the loop beside its motors, if any; ``pairs``: the controller's,
    whose ids and a_ij its proximity stop takes)."""
    phys = spec.physical
    loop = scenario.torque_loop
    return {
        **common, 'robot_id': spec.id,
        'integration_step_s': loop.period_s if loop.at_robot else scenario.integration_step_s,
        'initial_pose': list(spec.initial_pose),
        'torque_limit_nm': spec.torque_limit or 0.0,
        'torque_sanity_bound_nm': spec.torque_sanity_bound,
        # The velocity output drives a velocity-controlled robot.
        'input': 'velocity' if spec.output == 'velocity' else 'wheel_torque',
        **{f'physical.{name}': getattr(phys, name)
           for name in ('r', 'b', 'a', 'mc', 'mw', 'Ic', 'Iw', 'Im', 'd11', 'd22')},
        **robot_loop,
        **{key: value for key, value in (pairs or {}).items() if key != 'pairs.b_m'},
    }


def plants_refusal(scenario, mode, plants, processes='per-node', remote_robots=()):
    """Why ``scenario`` cannot run in ``mode`` on ``plants`` with the process layout
    ``processes`` and ``remote_robots``, or None. External plants run in real time,
    with the torque loop beside the motors (``robot_side`` hosts it; the single-rate
    law, unsafe live, has no place there), one process per node and every robot's
    nodes here."""
    if plants not in names.PLANTS:
        return f'plants must be one of {names.PLANTS}, got {plants!r}'
    if plants == 'external' and mode != 'realtime':
        return 'external plants run in real time: use --realtime'
    if plants == 'external' and not scenario.torque_loop.at_robot:
        return ("external plants need the torque loop at the robot (torque_loop {at: robot}): "
                "their robot_side node hosts it")
    if plants == 'external' and (processes != 'per-node' or remote_robots):
        return 'external plants run with one process per node and no remote robots'
    return None


def managed_nodes(scenario, mode, with_monitor, plants='sim'):
    """The fully qualified names of every lifecycle node of a trial, as the runner
    starts them (:func:`formation_trials.processes.trial_nodes`): the lifecycle
    manager's ``node_names``. The recorder and the marker node have params files of
    their own and are left out."""
    out = ['/' + names.REFERENCE_GENERATOR_NODE, '/' + names.RELAY_NODE]
    motors = names.ROBOT_SIDE_NODE if plants == 'external' else names.SIM_NODE
    for spec in scenario.robots:
        out += [scenario.robot_names.node(spec.id, motors),
                scenario.robot_names.node(spec.id, names.CONTROLLER_NODE)]
    if mode == 'lockstep':
        out.append('/' + names.CLOCK_NODE)
    if with_monitor:
        out.append('/' + names.COLLISION_MONITOR_NODE)
    return out


def params_file_content(scenario, mode='lockstep', relay=None, stall_timeout_s=None,
                        monitor=None, with_monitor=None, plants='sim'):
    """The params file of :func:`node_params`, in the ``ros__parameters`` form."""
    return {name: {'ros__parameters': values} for name, values in
            node_params(scenario, mode, relay, stall_timeout_s, monitor, with_monitor,
                        plants).items()}


class _NoAliasDumper(yaml.SafeDumper):
    # rcl's params-file parser knows no YAML anchors.
    def ignore_aliases(self, data):
        return True


def dump_params(content, stream=None):
    """YAML text of a params-file ``content`` (written to ``stream`` if given)."""
    return yaml.dump(content, stream, Dumper=_NoAliasDumper, sort_keys=False)


def write_params_file(scenario, path, mode='lockstep', relay=None, stall_timeout_s=None,
                      monitor=None, with_monitor=None, plants='sim'):
    """Write the params file for ``scenario`` to ``path``."""
    Path(path).write_text(dump_params(params_file_content(scenario, mode, relay, stall_timeout_s,
                                                          monitor, with_monitor, plants)))


def _plain(value):
    return [float(v) for v in value] if isinstance(value, (list, tuple)) else value


def main(argv=None):
    """Command-line entry point: print or write the params file of a scenario."""
    parser = argparse.ArgumentParser(prog='params', description=__doc__.splitlines()[0])
    parser.add_argument('scenario', type=Path)
    parser.add_argument('--mode', choices=MODES, default='lockstep')
    parser.add_argument('--out', type=Path, help='file to write (default: standard output)')
    parser.add_argument('--collision-monitor', action=argparse.BooleanOptionalAction,
                        default=None, help='whether the lifecycle manager manages the '
                        'collision monitor too (default: in realtime)')
    parser.add_argument('--plants', choices=names.PLANTS, default='sim',
                        help="who moves the robots: the project's dynamics nodes (sim) or "
                             'plants that are not its own, driven by robot_side nodes')
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        content = params_file_content(scenario, args.mode, with_monitor=args.collision_monitor,
                                      plants=args.plants)
    except (ScenarioError, ValueError) as err:
        print(f'params: {err}', file=sys.stderr)
        return 2
    if args.out:
        Path(args.out).write_text(dump_params(content))
    else:
        dump_params(content, sys.stdout)
    return 0


if __name__ == '__main__':
    sys.exit(main())
