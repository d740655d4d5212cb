"""The executor and signal handling of every process of the project: one
single-threaded executor, SIGINT and SIGTERM as a flag, SIGUSR1 for stacks."""

import faulthandler
import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.signals import SignalHandlerOptions


#: Both run every callback on the one spinning thread. ``events`` (rclpy's
#: EventsExecutor) queues ready entities in C++; ``single_threaded`` rebuilds a wait
#: set in Python on every wake-up, which costs about twice the CPU per message here:
#: enough that four robots at 50 Hz in realtime saturate two cores and diverge.
EXECUTORS = {'events': EventsExecutor, 'single_threaded': SingleThreadedExecutor}


def make_executor():
    """The executor named by ``FORMATION_EXECUTOR`` (default ``events``).

    Raises
    ------
    ValueError
        For a name not in :data:`EXECUTORS`.
    """
    name = os.environ.get('FORMATION_EXECUTOR', 'events')
    if name not in EXECUTORS:
        raise ValueError(f'FORMATION_EXECUTOR must be one of {sorted(EXECUTORS)}, got {name!r}')
    return EXECUTORS[name]()


def init_with_stop_flag(args=None):
    """``rclpy.init(args)`` without rclpy's signal handlers; returns a list that
    SIGINT and SIGTERM append to, for the caller's loop to check.

    rclpy's own handler would shut the context down under a callback that is
    taking a message, and an asynchronous KeyboardInterrupt can land in a callback
    the executor runs from C++ (it once left the trial runner hanging). SIGUSR1
    prints every thread's Python stack to stderr at once, even while the process
    is stuck in C (the trial runner asks for it before it kills a process that does
    not stop, or that stopped answering).
    """
    stop = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    return stop


def start_at_once(prog):
    """A ``start`` for :func:`run_nodes` in standalone use, with no lifecycle manager:
    each node is configured and activated at once; one that cannot be configured
    ends the process with status 2 and a line naming ``prog``."""
    def start(node):
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            print(f'{prog}: could not start (see the log line above)', file=sys.stderr)
            return 2
        node.trigger_activate()
        return 0
    return start


def run_node(node_class, args=None, start=None):
    """Spin one node of ``node_class`` until told to stop: :func:`run_nodes` of one."""
    return run_nodes(lambda: [node_class()], args, start)


def run_nodes(make_nodes, args=None, start=None):
    """Spin the nodes ``make_nodes()`` returns on one single-threaded executor until
    told to stop.

    The entry point of every executable: SIGINT or SIGTERM ends it with status 0
    (:func:`init_with_stop_flag`: the signals only raise a flag that the spin loop
    checks; SIGUSR1 prints the Python stacks). Once its nodes are destroyed and
    rclpy is shut down, the process ends there (:func:`end_process`): the
    interpreter's own finalization, whose garbage collection of what rclpy leaves
    hung processes for good after SIGINT (three times in the suite runs of
    2026-12-22, each then killed by the runner), is skipped.
    ``make_nodes`` runs after ``rclpy.init(args)``, so every node it creates takes
    its parameters from the same ``--ros-args`` (a params file keyed by fully
    qualified names serves nodes in different namespaces alike). ``start``, if
    given, is called with each new node before they spin; a non-zero status it
    returns ends the process at once with that status.
    """
    stop = init_with_stop_flag(args)
    nodes = []
    executor = None
    status = 0
    try:
        nodes = make_nodes()
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        for node in nodes:
            status = start(node) if start is not None else 0
            if status:
                break
        while not status and not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        if not status:
            for node in nodes:
                node.before_stop(executor)
    except ExternalShutdownException:
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    end_process(status)


def end_process(status):
    """End the process at once with ``status``, its output flushed (no atexit
    handlers or finalizers run: everything the nodes hold was closed when they
    were destroyed)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
