"""The outputs of a trial, rebuilt from its recording: :func:`analyse_source`,
:func:`write_analysis`.

A source is one of

- a bag (its directory or its ``.mcap`` file) recorded by the trial runner or by
  ``trial_recorder``: the scenario, true parameters included, is read from the
  bag's ``/trial/scenario`` (or given as ``scenario_path``), the trial from
  ``/reference`` and each robot's ``odom`` and ``internals`` (and, with the torque
  loop at the robot, its ``robot_loop/internals``: torques and Theta_hat), and who heard whom
  from each robot's ``radio/neighbour_broadcasts`` (what the relay delivered);
- the output directory of a distributed trial (its ``bag/`` is analysed);
- the output directory of ``simulate``: the centralized simulation of its
  ``scenario.yaml`` runs again (it repeats bit for bit).

The output directory receives what a trial writes (``metrics.json`` of the same
schema, ``samples.csv``, the plots, ``scenario.yaml``, ``provenance.json``) and the
pictures of :mod:`~.trial_figures` (formation snapshots, communication graph,
animation). A bag lacking some topics is analysed as far as it goes, and what was
missing is said in :attr:`Analysis.notes`. The command line is
:mod:`formation_trials.programs.analyze`.
"""

import dataclasses
import json
import math
import tempfile
from pathlib import Path

from rclpy.serialization import deserialize_message

from formation_tools.bag import PROVENANCE_TOPIC, SCENARIO_TOPIC, BagError, bag_contents, \
    read_messages
from formation_common.codecs import (
    INTERNAL_FIELDS, MessageError, bounded_message, broadcasts_from_msg, internals_from_msg,
    loop_internals_from_msg, planar_state, reference_from_msg)
from formation_tools.qos_matching import message_class
from formation_common import names
from formation_trials.periods import ROW_LAG_S, PeriodLog, build_trace, divergence
from formation_common.bounded_yaml import YamlError, load_yaml_text
from formation_lab.scenario import ScenarioError, load_scenario, parse_scenario
from formation_trials.outputs import trial_metrics, write_trial_outputs
from formation_lab.simulation import simulate
from formation_trials.trial_figures import write_trial_figures
from formation_common.trial_time import TrialStart, nanoseconds

ODOM_TYPE = names.ODOM.type


class AnalysisError(Exception):
    """A source that holds nothing to analyse; the message says why."""


@dataclasses.dataclass
class Analysis:
    """A trial rebuilt from its recording.

    Attributes
    ----------
    trace : Trace
    scenario : Scenario
        The scenario of the robots analysed (all of the trial's, unless some
        robot's odometry was missing).
    scenario_text : str
    mode : str
        ``lockstep``, ``realtime`` or ``centralized``.
    provenance : dict
        The recorded provenance (empty when the bag has none).
    timing : dict or None
        As the runner's ``metrics.json`` ``timing``, from the receive times.
    notes : list of str
        What was missing or refused, for the user.
    heard : dict or None
        ``{period: {receiver id: ids heard}}``: the broadcasts the relay delivered,
        or None when the source does not tell (a centralized simulation, a bag
        without ``radio/neighbour_broadcasts``).
    """

    trace: object
    scenario: object
    scenario_text: str
    mode: str
    provenance: dict
    timing: dict | None
    notes: list
    heard: dict | None = None


def analyse_source(source, scenario_path=None):
    """:class:`Analysis` of a bag or an output directory (see the module docstring).

    Raises
    ------
    BagError, AnalysisError, ScenarioError
    """
    source = Path(source)
    if source.is_dir() and not (source / 'metadata.yaml').exists() and \
            not list(source.glob('*.mcap')):
        if (source / 'bag').is_dir():
            return analyse_bag(source / 'bag', scenario_path)
        provenance = _read_json(source / 'provenance.json')
        if provenance.get('mode') == 'centralized' and (source / 'scenario.yaml').is_file():
            return _analyse_simulation(source / 'scenario.yaml', provenance)
        if provenance.get('mode') in ('lockstep', 'realtime'):
            raise AnalysisError(f'{source}: a {provenance["mode"]} trial without its bag '
                                '(run with --no-bag?)')
        raise AnalysisError(f'{source}: neither a bag nor the output directory of a trial '
                            '(no bag/, no metadata.yaml, no centralized scenario.yaml)')
    return analyse_bag(source, scenario_path)


def _read_json(path):
    try:
        return json.loads(Path(path).read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return {}


def _analyse_simulation(scenario_file, provenance):
    text = scenario_file.read_text(encoding='utf-8')
    scenario = load_scenario(scenario_file)
    return Analysis(simulate(scenario), scenario, text, 'centralized', provenance, None, [])


def analyse_bag(path, scenario_path=None):
    """:class:`Analysis` of the bag at ``path``.

    Raises
    ------
    BagError
        For a path that is not a readable bag.
    AnalysisError
        When the bag holds no scenario (and none is given) or no complete period.
    ScenarioError
        For a stored or given scenario that does not parse.
    """
    contents = bag_contents(path)
    notes = []
    if scenario_path is not None:
        scenario = load_scenario(scenario_path)
        text = Path(scenario_path).read_text(encoding='utf-8')
    elif SCENARIO_TOPIC in contents.texts:
        text = contents.texts[SCENARIO_TOPIC]
        source = f'{path}:{SCENARIO_TOPIC}'
        try:
            scenario = parse_scenario(load_yaml_text(text, source), source=source)
        except YamlError as err:
            raise ScenarioError(str(err)) from None
    else:
        raise AnalysisError(f'{path}: the bag carries no {SCENARIO_TOPIC}; give --scenario FILE')
    provenance = {}
    if PROVENANCE_TOPIC in contents.texts:
        provenance = json.loads(contents.texts[PROVENANCE_TOPIC])
    mode = provenance.get('mode')
    if mode not in ('lockstep', 'realtime'):
        mode = 'lockstep' if names.CLOCK.name in contents.topics else 'realtime'

    def present(topic, kind):
        found = contents.topics.get(topic)
        if found is None or found[1] == 0:
            notes.append(f'missing: {topic}')
            return False
        if found[0] != kind:
            notes.append(f'{topic} is {found[0]}, not {kind}: ignored')
            return False
        return True

    if not present(names.REFERENCE.name, names.REFERENCE.type):
        raise AnalysisError(f'{path}: nothing to analyse: ' + '; '.join(notes))
    odometry = {spec.id: bag_odometry_topic(contents, scenario, spec.id) for spec in scenario.robots}
    robots = [spec for spec in scenario.robots if present(odometry[spec.id], ODOM_TYPE)]
    if not robots:
        raise AnalysisError(f'{path}: nothing to analyse: no robot odometry ({"; ".join(notes)})')
    if len(robots) < len(scenario.robots):
        notes.append(f'analysed robots {[s.id for s in robots]} only')
        scenario = dataclasses.replace(scenario, robots=tuple(robots))
    without_internals = [spec.id for spec in robots
                         if not present(scenario.robot_names.topic(spec.id, names.INTERNALS),
                                        names.INTERNALS.type)]
    if without_internals:
        notes.append(f'no internals of robots {without_internals}: their estimates, torques '
                     'and phi_II are not available')
    without_loop = [spec.id for spec in robots if scenario.torque_loop.at_robot and not present(
        scenario.robot_names.topic(spec.id, names.LOOP_INTERNALS), names.LOOP_INTERNALS.type)]
    if without_loop:
        notes.append(f'no robot-loop internals of robots {without_loop}: their estimates, '
                     'torques and phi_II are not available')
    relayed = [spec.id for spec in robots
               if contents.topics.get(_heard_topic(scenario, spec.id), (None, 0))[1]]
    # A realtime bag's odometry is stamped with ROS time, on the trial's time from the
    # start instant it recorded (a bag without one stamped trial times).
    timed = mode == 'realtime' and contents.topics.get(names.TRIAL_START.name, (None, 0))[1]
    log, span, filed, heard = _fill_log(path, scenario, mode, odometry, without_internals,
                                        without_loop, relayed, notes,
                                        TrialStart(None if timed else 0))
    rows, diverged = _complete_rows(log, scenario, filed)
    if rows == 0:
        raise AnalysisError(f'{path}: no complete control period in the bag'
                            + (f' ({"; ".join(notes)})' if notes else ''))
    if rows < scenario.n_periods + 1 and not diverged:
        notes.append(f'the recording ends at t = {(rows - 1) * scenario.control_period_s:.3f} s '
                     f'of {scenario.duration_s:g} s')
    trace = build_trace(log, rows, diverged)
    return Analysis(trace, scenario, text, mode, provenance, log.timing(span), notes,
                    heard if relayed else None)


def _heard_topic(scenario, rid):
    return scenario.robot_names.topic(rid, names.NEIGHBOUR_BROADCASTS)


def _rows_until(log, rows, n_rows, heard_t, lag):
    """Realtime: make rows of every period up to ``lag`` [s] before the trial time
    ``heard_t`` (None: none); the number of rows then."""
    while (heard_t is not None and rows < n_rows and heard_t >= rows * log.period + lag
           and log.sample_row(rows)):
        rows += 1
    return rows


def _nan_internals(t):
    record = dict.fromkeys(INTERNAL_FIELDS, math.nan)
    record.update(t=t, neighbours_heard=0.0)
    return record


def _nan_loop(t):
    record = dict.fromkeys(('tau_right', 'tau_left', *(f'theta_hat_{m}' for m in range(6))),
                           math.nan)
    record['t'] = t
    return record


def bag_odometry_topic(contents, scenario, rid):
    """Robot ``rid``'s odometry in the bag: its ``odom``, or with an external plant its
    robot side's ``formation/odom`` (what the recorder records of such a trial)."""
    formation = scenario.robot_names.topic(rid, names.FORMATION_ODOM)
    if contents.topics.get(formation, (None, 0))[1]:
        return formation
    return scenario.robot_names.topic(rid, names.ODOM)


def _fill_log(path, scenario, mode, odometry, without_internals, without_loop, relayed, notes,
              start):
    """A :class:`PeriodLog` of the bag's messages (``odometry``: each robot's odometry
    topic), the wall span they cover [s],
    (realtime) the number of rows filed, and who heard whom
    (``{period: {receiver: ids}}``) for the robots in ``relayed``; odometry stamps
    are read on the trial's time from ``start`` (a :class:`TrialStart`, filled from the
    bag's ``/trial/start_time`` if it holds none; odometry before it is not filed).

    Realtime rows are made as the runner makes them (:meth:`PeriodLog.sample_row`):
    period k once a message received :data:`ROW_LAG_S` after its instant is read,
    and the rest at the bag's end; the relay's deliveries are filed by the period of
    their receive time. In lockstep
    the relay sends each robot one message per period, so a robot's n-th is period n.
    """
    log = PeriodLog(scenario)
    by_topic = {names.REFERENCE.name: ('reference', None),
                names.TRIAL_START.name: ('start', None)}
    for spec in scenario.robots:
        by_topic[odometry[spec.id]] = ('odom', spec.id)
        if spec.id not in without_internals:
            by_topic[scenario.robot_names.topic(spec.id, names.INTERNALS)] = ('internals', spec.id)
        else:
            log.placeholder['law'][spec.id] = _nan_internals(0.0)
        if spec.id in without_loop:
            log.placeholder['loop'][spec.id] = _nan_loop(0.0)
        elif scenario.torque_loop.at_robot:
            by_topic[scenario.robot_names.topic(spec.id, names.LOOP_INTERNALS)] = ('loop', spec.id)
    for rid in relayed:
        by_topic[_heard_topic(scenario, rid)] = ('heard', rid)
    heard, relayed_count = {}, dict.fromkeys(relayed, 0)
    classes = {'reference': message_class(names.REFERENCE.type),
               'internals': message_class(names.INTERNALS.type),
               'odom': message_class(ODOM_TYPE),
               'loop': message_class(names.LOOP_INTERNALS.type),
               'start': message_class(names.TRIAL_START.type)}
    refused = {}
    first = last = heard_t = None
    rows = 0
    n_rows = scenario.n_periods + 1
    for topic, _, stamp, data in read_messages(path, set(by_topic)):
        kind, rid = by_topic[topic]
        if mode == 'realtime':
            heard_t = start.trial_time(stamp)
            rows = _rows_until(log, rows, n_rows, heard_t, ROW_LAG_S)
        try:
            if kind == 'heard':
                msg = bounded_message(data, names.NEIGHBOUR_BROADCASTS, len(scenario.robots))
            else:
                msg = deserialize_message(data, classes[kind])
        except MessageError:
            refused[topic] = refused.get(topic, 0) + 1
            continue
        except Exception as err:  # noqa: BLE001 - rclpy raises whatever the C side reports
            raise BagError(f'{path}: {topic}: a message does not deserialize: {err}') from None
        try:
            if kind == 'start':
                if start.hear(nanoseconds(msg), stamp):
                    refused[topic] = refused.get(topic, 0) + 1
            elif kind == 'odom':
                _, *state = planar_state(msg)
                t = start.trial_time(nanoseconds(msg.header.stamp))
                if t is None or log.before_start(t):
                    continue
                log.add_odom(rid, t, tuple(state))
                if rid in without_internals:
                    log.internals[round(t / scenario.control_period_s)][rid] = _nan_internals(t)
                if rid in without_loop:
                    log.loop[round(t / scenario.control_period_s)][rid] = _nan_loop(t)
            elif kind == 'internals':
                log.add_internals(rid, internals_from_msg(msg))
                last = stamp
            elif kind == 'loop':
                record = loop_internals_from_msg(msg)
                if not log.before_start(record['t']):
                    log.add_loop_internals(rid, record)
            elif kind == 'heard':
                if mode == 'lockstep':
                    k = relayed_count[rid]
                elif heard_t is None:
                    continue
                else:
                    k = round(heard_t / scenario.control_period_s)
                relayed_count[rid] += 1
                heard.setdefault(k, {})[rid] = {shared.id for *_, shared in
                                                broadcasts_from_msg(msg, len(scenario.robots))}
            else:
                log.add_reference(reference_from_msg(msg))
                if first is None:
                    first = stamp
        except MessageError:
            refused[topic] = refused.get(topic, 0) + 1
    if mode == 'realtime':
        # The bag is whole: what was not heard by its end never will be.
        rows = _rows_until(log, rows, n_rows, heard_t, 0.0)
    for topic, count in refused.items():
        notes.append(f'{topic}: {count} messages refused (bad layout or values)')
    span = (last - first) * 1e-9 if first is not None and last is not None else 0.0
    return log, span, rows if mode == 'realtime' else None, heard


def _complete_rows(log, scenario, filed):
    """How many leading periods are complete (realtime: ``filed``), and the divergence
    that ended them."""
    n_rows = scenario.n_periods + 1
    available = filed
    rows = 0
    while rows < n_rows and (log.complete(rows) if available is None else rows < available):
        diverged = divergence(log, rows, scenario.divergence)
        rows += 1
        if diverged:
            return rows, diverged
    return rows, None


def write_analysis(analysis, source, out_dir, command_line, animation=True):
    """Write the outputs of ``analysis`` to ``out_dir``; return the metrics."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as scratch:
        scenario_file = Path(scratch) / 'scenario.yaml'
        scenario_file.write_text(analysis.scenario_text, encoding='utf-8')
        metrics = trial_metrics(analysis.trace, None if analysis.timing is None
                                else {'timing': analysis.timing})
        write_trial_outputs(
            analysis.trace, metrics, scenario_file, out_dir, command_line=command_line,
            mode=f'analysis of a {analysis.mode} trial',
            extra={'source': str(source), 'recorded': analysis.provenance,
                   'notes': analysis.notes})
    radii = [spec.comm_radius for spec in analysis.scenario.robots]
    write_trial_figures(analysis.trace, radii, out_dir, animation=animation,
                        heard=analysis.heard)
    return metrics
