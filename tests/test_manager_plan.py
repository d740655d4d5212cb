"""The lifecycle manager's plan: which transitions of which nodes, in which order,
for each request, from the nodes' present states (no ROS)."""

import pytest

from formation_trials.manager_plan import (
    ACTIVE, FINALIZED, INACTIVE, UNCONFIGURED, PlanError, Step, activation_groups,
    check_node_names, plan, summary)

REF, RELAY, CLOCK = '/reference_generator', '/range_relay', '/lockstep_clock'
SIM, CTRL = '/robot_1/robot_sim', '/robot_1/formation_controller'
#: Listed as the params file lists them: the clock is not last by chance here.
NODES = [CLOCK, REF, RELAY, SIM, CTRL]


def states(state, changes=None):
    """Every node of NODES in ``state``, but those of ``changes`` ({fqn: state})."""
    return {**dict.fromkeys(NODES, state), **(changes or {})}


def test_the_time_starters_are_activated_last_the_clock_after_the_reference():
    assert activation_groups(NODES) == [[RELAY, SIM, CTRL], [REF], [CLOCK]]
    # Realtime has no clock; a robot alone has neither starter.
    assert activation_groups([REF, SIM, CTRL]) == [[SIM, CTRL], [REF]]
    assert activation_groups([SIM, CTRL]) == [[SIM, CTRL]]


def test_startup_configures_everything_then_activates_group_by_group():
    assert plan('startup', NODES, states(UNCONFIGURED)) == [
        Step('configure', tuple(NODES)), Step('activate', (RELAY, SIM, CTRL)),
        Step('activate', (REF,)), Step('activate', (CLOCK,))]


def test_startup_does_only_what_is_left():
    """After a startup that failed half way: the configured nodes are not asked again."""
    now = states(INACTIVE, {SIM: UNCONFIGURED, RELAY: ACTIVE})
    assert plan('startup', NODES, now) == [
        Step('configure', (SIM,)), Step('activate', (SIM, CTRL)), Step('activate', (REF,)),
        Step('activate', (CLOCK,))]
    assert plan('startup', NODES, states(ACTIVE)) == []


def test_pause_stops_only_the_clock_and_resume_starts_it_last():
    assert plan('pause', NODES, states(ACTIVE)) == [Step('deactivate', (CLOCK,))]
    realtime = [fqn for fqn in NODES if fqn != CLOCK]
    assert plan('pause', realtime, {fqn: ACTIVE for fqn in realtime}) == [
        Step('deactivate', (REF,))]
    assert plan('resume', NODES, states(INACTIVE)) == [
        Step('activate', (RELAY, SIM, CTRL)), Step('activate', (REF,)),
        Step('activate', (CLOCK,))]
    assert plan('pause', NODES, states(INACTIVE)) == []


def test_reset_pauses_then_cleans_up_every_node():
    assert plan('reset', NODES, states(ACTIVE, {SIM: INACTIVE})) == [
        Step('deactivate', (CLOCK,)), Step('deactivate', (REF,)),
        Step('deactivate', (RELAY, CTRL)), Step('cleanup', tuple(NODES))]


def test_shutdown_goes_from_wherever_each_node_is():
    now = states(ACTIVE, {SIM: UNCONFIGURED, CTRL: FINALIZED})
    assert plan('shutdown', NODES, now) == [
        Step('deactivate', (CLOCK,)), Step('deactivate', (REF,)), Step('deactivate', (RELAY,)),
        Step('inactive_shutdown', (CLOCK, REF, RELAY)), Step('unconfigured_shutdown', (SIM,))]
    assert plan('shutdown', NODES, states(FINALIZED)) == []


@pytest.mark.parametrize('request_, now, fragment', [
    ('resume', states(INACTIVE, {SIM: UNCONFIGURED}),
     'resume: /robot_1/robot_sim is unconfigured: startup configures it'),
    ('startup', states(UNCONFIGURED, {CTRL: FINALIZED}),
     'startup: /robot_1/formation_controller is finalized'),
    ('reset', states(ACTIVE, {CLOCK: FINALIZED}), 'reset: /lockstep_clock is finalized'),
    ('pause', states(ACTIVE, {REF: 'in transition (13)'}),
     'pause: /reference_generator is in transition (13), between two states'),
])
def test_a_request_the_states_do_not_allow_is_refused_naming_the_node(request_, now, fragment):
    with pytest.raises(PlanError, match=fragment.replace('(', r'\(').replace(')', r'\)')):
        plan(request_, NODES, now)


def test_unknown_requests_and_missing_states_are_errors():
    with pytest.raises(ValueError, match='request must be one of'):
        plan('restart', NODES, states(ACTIVE))
    with pytest.raises(ValueError, match='no state for /robot_1/robot_sim'):
        plan('startup', NODES, {fqn: ACTIVE for fqn in NODES if fqn != SIM})


@pytest.mark.parametrize('names_, fragment', [
    ([], 'node_names is empty'),
    (None, 'node_names is empty'),
    (['robot_1/robot_sim'], "'robot_1/robot_sim' is not a fully qualified node name"),
    (['/robot_1/'], "'/robot_1/' is not a fully qualified"),
    (['/a//b'], "'/a//b' is not a fully qualified"),
    ([SIM, REF, SIM], '/robot_1/robot_sim is named twice'),
])
def test_bad_node_names_are_refused_naming_the_name(names_, fragment):
    with pytest.raises(ValueError, match=fragment):
        check_node_names(names_)


def test_good_node_names_pass_in_their_order():
    assert check_node_names(tuple(NODES)) == NODES


def test_summary_is_the_common_state_or_mixed():
    assert summary(states(ACTIVE)) == ACTIVE
    assert summary(states(ACTIVE, {SIM: INACTIVE})) == 'mixed'
