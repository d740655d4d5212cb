"""``ros2``: the verbs of the ROS 2 command line that this project's users type, for
the venv, which has no ros2 CLI (``scripts/env.sh`` puts this on PATH as ``ros2``
only when no real one is found; a real one is never shadowed).

The supported set (:data:`SUPPORTED`), each on the project's own tools:

- ``ros2 run PKG EXE [ARGS]``: the executable ``lib/PKG/EXE`` of the package's
  install prefix (ament_index), exec'd with ``ARGS``;
- ``ros2 topic list [-t]``, ``echo TOPIC [TYPE] [--once]``, ``hz TOPIC [-w N]``,
  ``info TOPIC [-v]`` (:mod:`formation_tools.topics`; echo and hz ask for the
  QoS every publisher offers, reliable and transient local only when all offer it,
  as Jazzy's echo adapts);
- ``ros2 bag info BAG``, ``play BAG [-r R] [--topics T ...] [-l]``, ``record
  [-a | TOPIC ...] [-o BAG] [-s mcap]`` (``baginfo``, ``replay``, ``trial_recorder``);
- ``ros2 lifecycle get NODE``, ``set NODE TRANSITION``
  (:mod:`formation_tools.lifecycle_client`);
- ``ros2 param list|get|set|describe NODE [NAME] [VALUE]``
  (:mod:`formation_tools.param_client`);
- ``ros2 node list``;
- ``ros2 interface show TYPE`` (:mod:`formation_tools.interfaces`: the project's
  messages and services, and every installed one).

Anything else is refused with one line naming this set, exit status 1. The lines
printed are those of the real verbs, so what the docs show holds on a full install.
"""

import argparse
import os
import signal
import sys
import time
from datetime import datetime

import rclpy
from rclpy.node import Node

from formation_common.executor import init_with_stop_flag, make_executor
from formation_tools import interfaces, lifecycle_client, param_client, topics

#: The verbs, by command, that this ``ros2`` supports.
SUPPORTED = {'run': (), 'topic': ('list', 'echo', 'hz', 'info'),
             'bag': ('info', 'play', 'record'), 'lifecycle': ('get', 'set'),
             'param': ('list', 'get', 'set', 'describe'), 'node': ('list',),
             'interface': ('show',)}
EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130
#: Discovery time without a daemon: Fast DDS announces a participant again every 3 s,
#: so one that missed a busy peer's first announcements has heard it by then.
SPIN_TIME_S = 3.0


def supported_line():
    """One line naming every supported verb."""
    return 'supported: ' + ', '.join(
        ' '.join((command, '|'.join(verbs))) if verbs else f'{command} PKG EXE'
        for command, verbs in SUPPORTED.items())


def refuse(words):
    """The one line for a command outside :data:`SUPPORTED`; exit status 1."""
    print(f"ros2: '{' '.join(['ros2', *words])}' is not supported here (the project's "
          f"ros2 for a venv without the ROS 2 CLI); {supported_line()}", file=sys.stderr)
    return EXIT_FAILED


def fqn(name):
    """A node name as typed (``robot_1/formation_controller``) made absolute."""
    return name if name.startswith('/') else '/' + name


def run_executable(package, executable, arguments):
    """Exec ``lib/<package>/<executable>`` of the package's prefix (never returns
    on success); 1 with one line when there is no such package or executable."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        print(f'Package not found: {package}', file=sys.stderr)
        return EXIT_FAILED
    path = os.path.join(prefix, 'lib', package, executable)
    if not os.access(path, os.X_OK):
        print(f'No executable found: {executable} (in {os.path.dirname(path)})', file=sys.stderr)
        return EXIT_FAILED
    os.execv(path, [path, *arguments])


def _parser():
    parser = argparse.ArgumentParser(prog='ros2', description="The project's ros2 for a venv "
                                     'without the ROS 2 CLI: ' + supported_line())
    commands = parser.add_subparsers(dest='command', required=True)
    topic = commands.add_parser('topic').add_subparsers(dest='verb', required=True)
    listing = topic.add_parser('list')
    listing.add_argument('-t', '--show-types', action='store_true')
    echo = topic.add_parser('echo')
    echo.add_argument('topic_name')
    echo.add_argument('message_type', nargs='?')
    echo.add_argument('--once', action='store_true', help='print the first message and exit')
    hz = topic.add_parser('hz')
    hz.add_argument('topic_name')
    hz.add_argument('-w', '--window', type=int, default=10000)
    info = topic.add_parser('info')
    info.add_argument('topic_name')
    info.add_argument('-v', '--verbose', action='store_true')
    node = commands.add_parser('node').add_subparsers(dest='verb', required=True)
    node_list = node.add_parser('list')
    lifecycle = commands.add_parser('lifecycle').add_subparsers(dest='verb', required=True)
    get = lifecycle.add_parser('get')
    get.add_argument('node_name')
    change = lifecycle.add_parser('set')
    change.add_argument('node_name')
    change.add_argument('transition', help='label (configure, activate, ...) or id')
    param = commands.add_parser('param').add_subparsers(dest='verb', required=True)
    param_list = param.add_parser('list')
    param_list.add_argument('node_name')
    for verb in ('get', 'describe', 'set'):
        each = param.add_parser(verb)
        each.add_argument('node_name')
        each.add_argument('parameter_name')
        if verb == 'set':
            each.add_argument('value', help='YAML: 0.3, true, [1, 2], lockstep')
    for each in (listing, node_list, info, get, change, *param.choices.values()):
        each.add_argument('--spin-time', type=float, default=SPIN_TIME_S,
                          help='seconds to discover the graph or await a service (default '
                               f'{SPIN_TIME_S:g})')
    interface = commands.add_parser('interface').add_subparsers(dest='verb', required=True)
    interface.add_parser('show').add_argument('type', help='pkg/msg/Name or pkg/srv/Name')
    bag = commands.add_parser('bag').add_subparsers(dest='verb', required=True)
    bag_info = bag.add_parser('info')
    bag_info.add_argument('bag_path')
    play = bag.add_parser('play')
    play.add_argument('bag_path')
    play.add_argument('-r', '--rate', default='1.0')
    play.add_argument('--topics', nargs='+')
    play.add_argument('-l', '--loop', action='store_true')
    record = bag.add_parser('record')
    record.add_argument('topics', nargs='*')
    record.add_argument('--topics', dest='more_topics', nargs='+', default=[])
    record.add_argument('-a', '--all', action='store_true')
    record.add_argument('-o', '--output')
    record.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                        help='only mcap: the bags of this project')
    return parser


def _interface(args):
    try:
        print(interfaces.show(args.type))
    except interfaces.InterfaceError as err:
        print(f'ros2 interface show: {err}', file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _bag(args):
    """``ros2 bag``: the project's baginfo, replay and trial_recorder."""
    if args.verb == 'info':
        from formation_tools.programs import baginfo
        return baginfo.main([args.bag_path])
    if args.verb == 'play':
        from formation_tools.programs import replay
        return replay.main([args.bag_path, '--rate', args.rate,
                            *(['--topics', *args.topics] if args.topics else []),
                            *(['--loop'] if args.loop else [])])
    wanted = [*args.topics, *args.more_topics]
    if args.all == bool(wanted):
        print('ros2 bag record: give topics or -a (--all), not both', file=sys.stderr)
        return EXIT_FAILED
    output = args.output or datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    # The trial recorder is the runner's (it stores provenance): run, not imported,
    # so the tools stay below the runner.
    return run_executable('formation_trials', 'trial_recorder',
                          [output, *(['--all'] if args.all else ['--topics', *wanted])])


def _graph(args, node, stop):
    """The verbs that look at the live graph through ``node``."""
    if args.command == 'topic' and args.verb in ('echo', 'hz'):
        if args.verb == 'echo':
            options = {'count': 1 if args.once else None, 'type_name': args.message_type}
        else:
            options = {'window': args.window, 'report': _hz_line}
        return topics.follow(node, args.verb, args.topic_name, lambda: bool(stop),
                             float('inf'), **options)
    if args.command in ('lifecycle', 'param'):
        executor = make_executor()
        try:
            return (_lifecycle if args.command == 'lifecycle' else _param)(args, node, executor)
        finally:
            executor.shutdown()
    _discover(node, args.spin_time, stop)
    if args.command == 'node':
        for name in topics.node_names(node):
            print(name)
        return EXIT_OK
    if args.verb == 'list':
        for topic, types, _, _ in topics.list_topics(node):
            print(f'{topic} [{", ".join(types)}]' if args.show_types else topic)
        return EXIT_OK
    lines = topics.topic_info(node, args.topic_name, args.verbose)
    if lines is None:
        print(f"Unknown topic '{args.topic_name}'", file=sys.stderr)
        return EXIT_FAILED
    print('\n'.join(lines))
    return EXIT_OK


def _discover(node, seconds, stop):
    """Let ``node`` discover the graph for ``seconds``, and on (up to as long again)
    while the graph still changed in the last second."""
    start = last_change = time.monotonic()
    seen = None
    while not stop:
        now = time.monotonic()
        view = (node.get_node_names_and_namespaces(), node.get_topic_names_and_types())
        if view != seen:
            seen, last_change = view, now
        if now - start >= seconds and (now - last_change >= 1.0 or now - start >= 2 * seconds):
            return
        rclpy.spin_once(node, timeout_sec=0.1)


def _hz_line(topic, figures):
    if figures is None:
        return f'{topic}: no rate yet'
    rate, low, high, std, n = figures
    return (f'average rate: {rate:.3f}\n\tmin: {low:.3f}s max: {high:.3f}s std dev: '
            f'{std:.5f}s window: {n + 1}')


def _lifecycle(args, node, executor):
    name = fqn(args.node_name)
    timeout = args.spin_time + 3.0
    try:
        if args.verb == 'get':
            label, state_id = lifecycle_client.lifecycle_state(node, executor, name, timeout)
            print(f'{label} [{state_id}]')
            return EXIT_OK
        offered = lifecycle_client.available_transitions(node, executor, name, timeout)
    except TimeoutError:
        print(f'Node not found: {name} (no lifecycle services within {timeout:g} s)',
              file=sys.stderr)
        return EXIT_FAILED
    chosen = [t for t in offered if args.transition in (t.transition.label, str(t.transition.id))]
    if not chosen:
        print('Unknown transition requested, available ones are:\n' + '\n'.join(
            f'- {t.transition.label} [{t.transition.id}]' for t in offered), file=sys.stderr)
        return EXIT_FAILED
    transition = chosen[0]
    try:
        lifecycle_client.change_states(
            node, executor, [name], transition.transition.id, timeout,
            states=(transition.start_state.id, transition.goal_state.id))
    except lifecycle_client.TransitionFailed:
        print('Transitioning failed')
        return EXIT_FAILED
    print('Transitioning successful')
    return EXIT_OK


def _param(args, node, executor):
    name = fqn(args.node_name)
    timeout = args.spin_time + 3.0
    try:
        if args.verb == 'list':
            print('\n'.join(f'  {each}' for each in
                            param_client.list_names(node, executor, name, timeout)))
        elif args.verb == 'get':
            value = param_client.get_value(node, executor, name, args.parameter_name, timeout)
            print(param_client.value_line(value))
        elif args.verb == 'describe':
            descriptor = param_client.describe(node, executor, name, args.parameter_name,
                                               timeout)
            print('\n'.join(param_client.description_lines(descriptor)))
        else:
            try:
                param_client.set_value(node, executor, name, args.parameter_name, args.value,
                                       timeout)
            except param_client.ParameterFailure as err:
                print(f'Setting parameter failed: {err}')
                return EXIT_FAILED
            print('Set parameter successful')
    except param_client.ParameterFailure as err:
        print(str(err), file=sys.stderr)
        return EXIT_FAILED
    except TimeoutError:
        print(f'Node not found: {name} (no parameter services within {timeout:g} s)',
              file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def main(argv=None):
    """Command-line entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # Output into `| head` ends quietly, as the real ros2's does.
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    if argv[:1] in (['-h'], ['--help']):
        _parser().print_help()
        return EXIT_OK
    if not argv:
        print(f'usage: ros2 COMMAND ...; {supported_line()}', file=sys.stderr)
        return EXIT_FAILED
    if argv[0] not in SUPPORTED:
        return refuse(argv[:1])
    if argv[0] == 'run':
        if len(argv) < 3 or argv[1].startswith('-'):
            print('usage: ros2 run PKG EXE [ARGS ...] (no options of its own here, such as '
                  '--prefix)', file=sys.stderr)
            return EXIT_FAILED
        return run_executable(argv[1], argv[2], argv[3:])
    verbs = [word for word in argv[1:] if not word.startswith('-')][:1]
    if not verbs or verbs[0] not in SUPPORTED[argv[0]]:
        if '-h' in argv[1:2] or '--help' in argv[1:2]:
            _parser().parse_args(argv)
        return refuse(argv[:1] + verbs)
    args = _parser().parse_args(argv)
    if args.command == 'bag':
        return _bag(args)
    if args.command == 'interface':
        return _interface(args)
    stop = init_with_stop_flag()
    node = Node(f'_ros2cli_{os.getpid()}', start_parameter_services=False)
    try:
        return _graph(args, node, stop)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
