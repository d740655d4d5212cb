"""What the lifecycle manager does for each request: which transitions, of which
nodes, in which order (:func:`plan`), from the nodes' present states. ROS-free; the
node is :mod:`formation_trials.lifecycle_manager`.

The order is the trial runner's (:func:`activation_groups`): every node that reacts
to the trial's time is activated before the nodes that start it, the reference
generator and then (lockstep) the clock, whose t = 0 tick the others must not miss;
deactivation goes the other way, so in lockstep the clock stops first and no period
starts while a robot is already inactive. A pause deactivates only the owner of the
trial's time (the clock in lockstep, the reference generator in realtime): the
period under way then completes, and resumed, the trial goes on from there. Nodes of one group change state together
(one request each, all at once), as the runner asks them.

States and transitions are the lifecycle's own labels (``unconfigured``,
``inactive``, ``active``, ``finalized``; ``configure``, ``activate``...), so that
this module needs no message type; a state this module does not know (a node
between two states) is refused, named.
"""

from dataclasses import dataclass

from formation_common import names

UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED = 'unconfigured', 'inactive', 'active', 'finalized'
#: The primary states.
STATES = (UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED)

#: ``transition: (the state it starts from, the state it ends in)``. Shutdown has one
#: transition per start state, as in the lifecycle.
TRANSITIONS = {
    'configure': (UNCONFIGURED, INACTIVE),
    'activate': (INACTIVE, ACTIVE),
    'deactivate': (ACTIVE, INACTIVE),
    'cleanup': (INACTIVE, UNCONFIGURED),
    'unconfigured_shutdown': (UNCONFIGURED, FINALIZED),
    'inactive_shutdown': (INACTIVE, FINALIZED),
}

#: What the manager can be asked, in the order of its services.
REQUESTS = ('startup', 'pause', 'resume', 'reset', 'shutdown')

#: The nodes that start the trial's time, by node name, in the order they are
#: activated after every other node.
TIME_STARTERS = (names.REFERENCE_GENERATOR_NODE, names.CLOCK_NODE)


class PlanError(ValueError):
    """A request that the nodes' present states do not allow; the message names the
    node and its state."""


@dataclass(frozen=True)
class Step:
    """One transition, asked of ``nodes`` (fully qualified names) all at once."""

    transition: str
    nodes: tuple


def check_node_names(fqns):
    """``fqns`` as a list, checked: one or more distinct fully qualified node names.

    Raises
    ------
    ValueError
        Naming the first name that is not absolute, ends in ``/`` or is repeated, or
        saying that there is none.
    """
    fqns = list(fqns or ())
    if not fqns:
        raise ValueError('node_names is empty: name the fully qualified names of the '
                         "trial's nodes (the params file of `params SCENARIO` has them)")
    seen = set()
    for fqn in fqns:
        if not isinstance(fqn, str) or not fqn.startswith('/') or fqn.endswith('/') \
                or '//' in fqn:
            raise ValueError(f'node_names: {fqn!r} is not a fully qualified node name '
                             "(such as '/robot_1/robot_sim')")
        if fqn in seen:
            raise ValueError(f'node_names: {fqn} is named twice')
        seen.add(fqn)
    return fqns


def activation_groups(fqns):
    """``fqns`` in activation order: a list of groups, each activated all at once.

    First every node but the time starters (in the order given), then each
    :data:`TIME_STARTERS` node present, one group each; empty groups are left out.
    """
    def starter(fqn):
        name = fqn.rpartition('/')[2]
        return TIME_STARTERS.index(name) if name in TIME_STARTERS else None

    groups = [[fqn for fqn in fqns if starter(fqn) is None]]
    groups += [[fqn for fqn in fqns if starter(fqn) == rank] for rank in range(len(TIME_STARTERS))]
    return [group for group in groups if group]


def summary(states):
    """One word for the states ``{fqn: state}`` of every managed node: the state they
    all are in, or ``mixed``."""
    found = set(states.values())
    return found.pop() if len(found) == 1 else 'mixed'


def plan(request, fqns, states):
    """The steps that carry out ``request`` on the nodes ``fqns``, from their present
    ``states`` (``{fqn: state}``); an empty list when there is nothing to do.

    - ``startup``: configure every unconfigured node, then activate every inactive
      one, group by group (:func:`activation_groups`);
    - ``pause``: deactivate the node that owns the trial's time, the last
      activation group (the clock in lockstep, the reference generator in
      realtime); every other node stays active, so nothing of the period under way
      is lost (an inactive node ignores its inputs), and the trial waits;
    - ``resume``: activate every inactive node, as startup does; refused while a
      node is unconfigured (startup configures it);
    - ``reset``: deactivate every active node, the groups in reverse order, then
      clean up every node, so that a following startup configures them for a
      second trial;
    - ``shutdown``: deactivate as reset does, then shut every node down from where
      it is.

    Raises
    ------
    PlanError
        For a request the states do not allow: a node finalized (for startup,
        resume and reset), unconfigured (resume), or in a state this module does not
        know.
    ValueError
        For an unknown request, or a node of ``fqns`` without a state.
    """
    if request not in REQUESTS:
        raise ValueError(f'request must be one of {REQUESTS}, got {request!r}')
    missing = [fqn for fqn in fqns if fqn not in states]
    if missing:
        raise ValueError(f'no state for {", ".join(missing)}')
    for fqn in fqns:
        if states[fqn] not in STATES:
            raise PlanError(f'{request}: {fqn} is {states[fqn]}, between two states')
        if states[fqn] == FINALIZED and request != 'shutdown':
            raise PlanError(f'{request}: {fqn} is finalized (shut down): only a new process '
                            'of it can take part')
        if states[fqn] == UNCONFIGURED and request == 'resume':
            raise PlanError(f'resume: {fqn} is unconfigured: startup configures it')
    now = dict(states)
    steps = []

    def add(transition, group):
        start, end = TRANSITIONS[transition]
        chosen = tuple(fqn for fqn in group if now[fqn] == start)
        if chosen:
            steps.append(Step(transition, chosen))
            now.update(dict.fromkeys(chosen, end))

    groups = activation_groups(fqns)
    if request in ('startup', 'resume'):
        if request == 'startup':
            add('configure', fqns)
        for group in groups:
            add('activate', group)
        return steps
    if request == 'pause':
        add('deactivate', groups[-1])
        return steps
    for group in reversed(groups):
        add('deactivate', group)
    if request == 'reset':
        add('cleanup', fqns)
    elif request == 'shutdown':
        add('inactive_shutdown', fqns)
        add('unconfigured_shutdown', fqns)
    return steps
