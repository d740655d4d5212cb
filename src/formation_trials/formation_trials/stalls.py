"""What the trial runner reads of ``/diagnostics``: the lockstep clock owner's stall
report (its ERROR status), :func:`stall_report`, :class:`StallReport`; and the robots'
own proximity stops (:func:`own_stops`)."""

import dataclasses
import re

from diagnostic_msgs.msg import DiagnosticStatus

from formation_common import names


@dataclasses.dataclass(frozen=True)
class StallReport:
    """The clock owner's report of a lockstep stall (its ERROR status on ``/diagnostics``).

    Attributes
    ----------
    message : str
        The line it logged, which ends the trial.
    silent : tuple of str
        Fully qualified names of the nodes that published nothing when asked.
    behind : str
        The first node behind in each waiting robot's chain: text that names nodes,
        sometimes two alternatives (``/range_relay or a neighbour of ...``).
    """

    message: str
    silent: tuple
    behind: str

    def blames(self, fqns):
        """Whether the report blames one of the nodes ``fqns``: one named silent or,
        with none silent, one named behind (whole names only)."""
        if self.silent:
            return any(fqn in self.silent for fqn in fqns)
        return any(re.search(re.escape(fqn) + r'(?![\w/])', self.behind) for fqn in fqns)


def stall_report(msg):
    """The clock owner's :class:`StallReport` in the DiagnosticArray ``msg`` (the last
    one, if several), or None."""
    report = None
    for status in msg.status:
        if status.name == '/' + names.CLOCK_NODE and status.level == DiagnosticStatus.ERROR:
            values = {value.key: value.value for value in status.values}
            silent = values.get(names.STALL_SILENT_KEY, '')
            report = StallReport(status.message, tuple(fqn for fqn in silent.split(',') if fqn),
                                 values.get(names.STALL_BEHIND_KEY, ''))
    return report


def own_stops(msg):
    """``{robot namespace: reason}`` of the robot sides in the DiagnosticArray ``msg``
    whose own proximity stop has engaged (:data:`names.PROXIMITY_STOP_KEY`)."""
    out = {}
    for status in msg.status:
        for value in status.values:
            if value.key == names.PROXIMITY_STOP_KEY and value.value != names.PROXIMITY_NEVER:
                robot = status.name.strip('/').rpartition('/')[0] or status.name
                out[robot] = f'its own proximity stop: {value.value[:300]}'
    return out
