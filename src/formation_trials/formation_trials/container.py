"""``trial_container``: many nodes of a trial in one process, on one executor.

    trial_container --robots 1-16,20 [--with reference_generator,range_relay,lockstep_clock]
        --ros-args --params-file params.yaml

Each robot gets its dynamics node and its controller in its own namespace
(``/robot_<id>/robot_sim``, ``/robot_<id>/formation_controller``); ``--with`` adds
the trial-wide nodes. They are the same lifecycle nodes, on the same topics, with
the same parameters (the params file is keyed by fully qualified node name, so one
file serves every node of the process) as when each runs in its own process: only
the process boundary moves. All of them are spun by one single-threaded executor
(:func:`formation_common.executor.make_executor`), so callbacks never run
concurrently and a lockstep trial gives the same result bit for bit.

Why: a process costs about 70 MiB and its executor a fixed amount of CPU per
wake-up, so 2N + 3 processes stop fitting a small machine long before the nodes'
own work does; one process for many robots carries tens of robots here.
"""

import argparse
import sys

from rclpy.utilities import remove_ros_args

from formation_controller.node import FormationControllerNode
from formation_common import names
from reference_generator.node import ReferenceGeneratorNode
from formation_common.executor import run_nodes
from formation_network.clock_node import LockstepClockNode
from formation_network.relay_node import RangeRelayNode
from robot_sim_node.sim_node import RobotSimNode

#: The trial-wide nodes ``--with`` may add, by executable name.
TRIAL_NODES = {'reference_generator': ReferenceGeneratorNode, 'range_relay': RangeRelayNode,
               'lockstep_clock': LockstepClockNode}
#: The nodes of one robot, by executable name, in the order they are created.
ROBOT_NODES = {names.SIM_NODE: RobotSimNode, names.CONTROLLER_NODE: FormationControllerNode}


def hosted_nodes(robot_ids, trial_nodes=(), robots=names.RobotNames()):
    """``[(executable, fully qualified name)]`` of the nodes one container runs, the
    robots' in the namespaces of ``robots`` (a :class:`formation_common.names.RobotNames`)."""
    out = [(name, f'/{name}') for name in trial_nodes]
    for rid in robot_ids:
        out += [(name, robots.node(rid, name)) for name in ROBOT_NODES]
    return out


def container_arguments(robot_ids, trial_nodes=(), robots=names.RobotNames()):
    """The command-line arguments (before ``--ros-args``) selecting those nodes."""
    out = ['--robots', ','.join(str(rid) for rid in robot_ids)] if robot_ids else []
    if robot_ids and robots != names.RobotNames():
        out += ['--robot-namespace', robots.namespace_format]
    return out + (['--with', ','.join(trial_nodes)] if trial_nodes else [])


def make_nodes(robot_ids, trial_nodes=(), robots=names.RobotNames()):
    """Create the nodes of :func:`hosted_nodes` (after ``rclpy.init``)."""
    nodes = [TRIAL_NODES[name]() for name in trial_nodes]
    for rid in robot_ids:
        nodes += [node_class(namespace=robots.namespace(rid)) for node_class in ROBOT_NODES.values()]
    return nodes


def robot_id_list(text):
    """argparse type of distinct robot ids: ``1,2,5`` or ranges ``1-16,20``."""
    ids = []
    try:
        for part in (p.strip() for p in text.split(',')):
            if not part:
                continue
            low, dash, high = part.partition('-')
            ids += list(range(int(low), int(high) + 1)) if dash else [int(low)]
    except ValueError:
        raise argparse.ArgumentTypeError(f'robot ids must be integers or ranges, got {text!r}') from None
    if len(set(ids)) != len(ids) or any(rid < 0 for rid in ids):
        raise argparse.ArgumentTypeError(f'robot ids must be distinct and >= 0, got {text!r}')
    return ids


def _node_list(text):
    names = [part.strip() for part in text.split(',') if part.strip()]
    unknown = sorted(set(names) - set(TRIAL_NODES))
    if unknown or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f'--with takes distinct names among {sorted(TRIAL_NODES)}, got {text!r}')
    return names


def main(args=None):
    """Entry point of ``ros2 run formation_trials trial_container``."""
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog='trial_container', description=__doc__.splitlines()[0])
    parser.add_argument('--robots', type=robot_id_list, default=[],
                        help='ids of the robots whose two nodes to run: 1,2,5 or 1-16,20')
    parser.add_argument('--with', dest='trial_nodes', type=_node_list, default=[],
                        help=f'comma-separated trial-wide nodes to run too: {", ".join(TRIAL_NODES)}')
    parser.add_argument('--robot-namespace', default=names.ROBOT_NAMESPACE_FORMAT,
                        help="the robots' namespaces, {id} the robot's id (default %(default)s)")
    own = parser.parse_args(remove_ros_args(argv)[1:])
    if not own.robots and not own.trial_nodes:
        parser.error('nothing to run: give --robots and/or --with')
    refused = names.namespace_format_refusal(own.robot_namespace)
    if refused:
        parser.error(refused)
    robots = names.RobotNames(own.robot_namespace)
    return run_nodes(lambda: make_nodes(own.robots, own.trial_nodes, robots), argv)


if __name__ == '__main__':
    sys.exit(main())
