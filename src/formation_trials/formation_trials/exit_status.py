"""A trial's exit status, decided once from what was observed: :func:`exit_status`.

The runner (:class:`formation_trials.trial.TrialRunner`) and ``./scripts/simulate``
collect a :class:`TrialOutcome` and call :func:`exit_status` before they write
any output, so that ``provenance.json`` holds the status the process exits with.
Nothing here imports rclpy.

The statuses, strongest first (the first that applies is the status):

- 130 (:data:`EXIT_INTERRUPTED`): told to stop (SIGINT, SIGTERM).
- 3 (:data:`EXIT_FAILURE`): the trial could not run as planned: a node that could
  not start or be configured, a stalled lockstep exchange, a process that died
  while it ran. What it recorded is then not a result of the scenario, whatever it
  shows.
- 4 (:data:`EXIT_STARVED`): realtime, the machine could not keep real time: a
  controller ran the law below the rate bound, or a robot's physics fell behind the
  wall clock (:mod:`formation_trials.realtime_watch`); the runner ended the trial
  there. What it recorded is the machine's, not the law's, safe or not, so this
  outranks an unsafe result (whose lines are said too).
- 1 (:data:`EXIT_UNSAFE`): it ran, and the result is not a safe run of the law: a
  divergence, a collision in the metrics, a robot the collision monitor or the
  e-stop stopped, or a second publisher on a robot's command topic.
- 3 again for a run that was otherwise clean but whose processes did not all end
  cleanly when stopped (one killed after its grace period, or a non-zero exit):
  the trial's record is whole, so an unsafe result still says 1.
- 0 (:data:`EXIT_OK`): none of these.

2 (:data:`EXIT_SCENARIO`) is the command line's, for a scenario, output directory
or domain that cannot be used; no trial runs then.
"""

from dataclasses import dataclass, field

EXIT_OK, EXIT_UNSAFE, EXIT_SCENARIO, EXIT_FAILURE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
EXIT_STARVED = 4


@dataclass(frozen=True)
class TrialOutcome:
    """What a trial's run observed that bears on its exit status.

    Attributes
    ----------
    interrupted : bool
        The run was told to stop.
    failure : str or None
        Why the trial could not run to its end (a node not started or configured, a
        stall, a lockstep process that died).
    died : tuple of str
        Realtime: processes that died while the trial went on.
    unclean_stop : bool
        A process ended with a non-zero code when stopped (or had to be killed).
    diverged : dict or None
        The first divergence (robot, time, reason).
    unsafe : str or None
        Why the trial was ended as unsafe (a second publisher on a command topic).
    stops : dict
        ``{robot or 'e_stop': reason}`` of the safety stops heard.
    collisions : int
        Samples of the metrics in which two robots were closer than their radii.
    starved : str or None
        Realtime: why the trial could not keep real time.
    """

    interrupted: bool = False
    failure: str | None = None
    died: tuple = ()
    unclean_stop: bool = False
    diverged: dict | None = None
    unsafe: str | None = None
    stops: dict = field(default_factory=dict)
    collisions: int = 0
    starved: str | None = None


def exit_status(outcome: TrialOutcome) -> int:
    """The exit status of a trial with ``outcome`` (the module docstring's order)."""
    if outcome.interrupted:
        return EXIT_INTERRUPTED
    if outcome.failure is not None or outcome.died:
        return EXIT_FAILURE
    if outcome.starved is not None:
        return EXIT_STARVED
    if outcome.diverged or outcome.unsafe is not None or outcome.stops or outcome.collisions:
        return EXIT_UNSAFE
    return EXIT_FAILURE if outcome.unclean_stop else EXIT_OK


def finished(status: int) -> bool:
    """Whether a trial of ``status`` ran to its end (what ``provenance.json`` says as
    ``finished``): all but a failure, a starved trial and an interruption."""
    return status not in (EXIT_FAILURE, EXIT_STARVED, EXIT_INTERRUPTED)
