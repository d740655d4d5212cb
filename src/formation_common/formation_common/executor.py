"""The executor and signal handling of every process of the project: one
single-threaded executor, SIGINT and SIGTERM as a flag, SIGUSR1 for stacks."""

import ctypes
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
        sys.stdout.flush()
        sys.stderr.flush()
        exit_after(TEARDOWN_S + TEARDOWN_PER_NODE_S * len(nodes), status)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    end_process(status)


#: How long destroying a process's nodes may take before the process ends anyway
#: [s]: a fixed part and one per node (destroying a node takes up to ~0.2 s on a
#: loaded machine). Destroying an endpoint can deadlock in rclpy under load, the GIL
#: against a middleware lock (ros2/rclpy#1722): on the suite's two workers three
#: dynamics nodes hung so in one run, in destroy_subscription and destroy_service,
#: until the runner killed them. The bound stays below the runner's grace (10 s +
#: 0.3 s per node).
TEARDOWN_S = 5.0
TEARDOWN_PER_NODE_S = 0.2


def exit_after(seconds, status):
    """End the process with ``status`` after ``seconds``, whatever the interpreter is
    doing then: a POSIX timer whose thread, the C library's own, calls ``_exit``, so
    it needs no GIL (a Python timer thread could not run while the main thread holds
    the GIL in a deadlock). Returns False where there is no such timer (not Linux)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        timer_create, timer_settime = libc.timer_create, libc.timer_settime
    except (OSError, AttributeError):
        return False
    event = _SigEvent(sigev_value=status, sigev_notify=_SIGEV_THREAD,
                      function=ctypes.cast(libc._exit, ctypes.c_void_p))
    timer = ctypes.c_void_p()
    if timer_create(_CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)) != 0:
        return False
    whole = int(seconds)
    when = _ITimerSpec(it_value=_TimeSpec(whole, int((seconds - whole) * 1e9)))
    return timer_settime(timer, 0, ctypes.byref(when), None) == 0


_CLOCK_MONOTONIC = 1
_SIGEV_THREAD = 2


class _SigEvent(ctypes.Structure):
    """``struct sigevent`` of Linux (64 bytes), its SIGEV_THREAD member."""
    _fields_ = [('sigev_value', ctypes.c_long), ('sigev_signo', ctypes.c_int),
                ('sigev_notify', ctypes.c_int), ('function', ctypes.c_void_p),
                ('attributes', ctypes.c_void_p), ('pad', ctypes.c_int * 8)]


class _TimeSpec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


class _ITimerSpec(ctypes.Structure):
    _fields_ = [('it_interval', _TimeSpec), ('it_value', _TimeSpec)]


def end_process(status):
    """End the process at once with ``status``, its output flushed (no atexit
    handlers or finalizers run: everything the nodes hold was closed when they
    were destroyed)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
