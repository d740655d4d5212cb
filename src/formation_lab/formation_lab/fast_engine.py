"""The fast study engine: the centralized simulation, compiled.

:func:`simulate_fast` runs a scenario as :func:`formation_lab.simulation.simulate`
(the reference engine) does, with a lockstep radio of one delay and one loss
probability (:func:`formation_lab.simulation.make_radio`), and returns the same
:class:`~formation_lab.trace.Trace`. It is not a second implementation: its
period loop (:mod:`formation_lab.fast_periods`) calls the kernels the nodes and the
per-robot runtimes call (:mod:`formation_loops.kernel`: the law, the physics, the
loops, the neighbour memory's and the robot side's rules), compiled by numba, in
the order the reference engine calls them, so both give the same bits
(``tests/test_fast_engine.py``; docs/performance.md says what was measured).

Compiling takes tens of seconds, once per process; numba keeps the machine code in
a cache directory named after the sources of every kernel (:func:`cache_dir`), so
a change to any kernel compiles afresh and an unchanged tree loads in about a
second.
"""

import hashlib
import inspect
import json
import math
import os
from dataclasses import astuple

import numpy as np

from formation_loops.kernel import KERNELS
from formation_controller.baselines import (
    BASELINE_KINDS, BASELINE_STOPPING_GAINS, baseline_type, gains_tuple, is_baseline)
from formation_controller.bump import Bump, beta_violation
from formation_controller.realization import loop_config
from formation_controller.velocity_output import VelocityLimits
from formation_loops.torque_loop import SET_POINT_BOUNDS
from formation_robot.command_guard import COMMAND_TIMEOUT_PERIODS
from robot_sim_node.physics import (
    STATE_NOT_FINITE, TAU_LEFT_NOT_FINITE, TAU_RIGHT_NOT_FINITE, RobotPhysics)
from robot_sim_node.wheel_speed_loop import WheelSpeedPI
from formation_lab import fast_periods as fp, fast_plant, jit
from formation_lab.simulation import absurd_speed, make_radio, simulate
from formation_lab.trace import Trace

#: The engines a study can run its scenarios on.
ENGINES = ('fast', 'reference')
_REFERENCE_TABLES = {}
_COMPILED = []


def cache_dir():
    """Where numba keeps the compiled engine: under ``$XDG_CACHE_HOME`` (default
    ``~/.cache``), ``formation/numba/<hash>``, the hash of the sources of every
    kernel and of the engine (numba itself would only notice a change to the file
    of the function it compiles)."""
    digest = hashlib.sha256()
    # Sorted: the registry's order is the order of imports, which varies.
    for name, source in sorted((f'{fn.__module__}.{fn.__qualname__}', inspect.getsource(fn))
                               for fn in KERNELS):
        digest.update(name.encode() + source.encode())
    for module in (fp, fast_plant, jit):
        digest.update(inspect.getsource(module).encode())
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return os.path.join(base, 'formation', 'numba', digest.hexdigest()[:16])


def compiled_run():
    """:func:`formation_lab.fast_periods.run_periods`, compiled (once per process;
    from the cache where another process compiled it: processes that start together
    take turns, so that one compiles and the others load)."""
    if not _COMPILED:
        import fcntl

        import numba

        folder = cache_dir()
        os.makedirs(folder, exist_ok=True)
        numba.config.CACHE_DIR = folder
        jit.register_kernels()
        run = numba.njit(cache=True)(fp.run_periods)
        tiny = _tiny_scenario()
        with open(os.path.join(folder, 'compile.lock'), 'w', encoding='utf-8') as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            setup = make_setup(tiny, 0, 0.0, 0)
            run(setup, make_work(tiny, setup), make_record(setup))
        _COMPILED.append(run)
    return _COMPILED[0]


def _tiny_scenario():
    """A scenario of one period that makes numba compile (or load) the engine for the
    argument types of every run."""
    from formation_lab.scenario import parse_scenario
    return parse_scenario({
        'name': 'compile', 'duration_s': 0.01, 'control_period_s': 0.01,
        'sample_period_s': 0.01,
        'reference': {'type': 'line', 'start_m': [0, 0], 'velocity_mps': [0.5, 0]},
        'controller': {'k0': 0.9, 'k_phi': 1.0, 'L_diag': [20, 20], 'gamma_diag': [2] * 6,
                       'p': 3},
        'robot_defaults': {'safety_radius_m': 1.0, 'comm_radius_m': 6.0,
                           'physical': {'r': 0.15, 'b': 0.75, 'a': 0.3, 'mc': 30.0, 'mw': 1.0,
                                        'Ic': 15.625, 'Iw': 0.005, 'Im': 0.0025, 'd11': 5.0,
                                        'd22': 5.0},
                           'theta_hat0': [0] * 6},
        'robots': [{'id': 1, 'offset_m': [0, 0], 'initial_pose': [0, 0, 0]}]})


def reference_table(scenario):
    """The reference at every period of ``scenario`` (rows of
    :data:`formation_common.values.REFERENCE_FIELDS`), computed once per process for
    each reference, period and duration: every run of a study shares it."""
    key = (json.dumps(scenario.reference_config, sort_keys=True, default=str),
           scenario.control_period_s, scenario.n_periods)
    table = _REFERENCE_TABLES.get(key)
    if table is None:
        from formation_common.values import reference_tuple
        dt = scenario.control_period_s
        table = np.array([reference_tuple(scenario.reference.sample(k * dt))
                          for k in range(scenario.n_periods + 1)])
        _REFERENCE_TABLES.clear()
        _REFERENCE_TABLES[key] = table
    return table


def simulate_on(engine, scenario, delay_s=0.0, loss=0.0, seed=0):
    """Run ``scenario`` on ``engine`` (one of :data:`ENGINES`) over a lockstep radio
    with ``delay_s``, ``loss`` and ``seed``; the :class:`~formation_lab.trace.Trace`."""
    if engine == 'fast':
        return simulate_fast(scenario, delay_s, loss, seed)
    if engine == 'reference':
        return simulate(scenario, radio=make_radio(scenario, delay_s, loss, seed))
    raise ValueError(f'engine must be one of {ENGINES}, got {engine!r}')


def simulate_fast(scenario, delay_s=0.0, loss=0.0, seed=0, *, compiled=True):
    """Run ``scenario`` to its end, or until it diverges, over a lockstep radio with
    ``delay_s``, ``loss`` and ``seed`` (:func:`formation_lab.simulation.make_radio`).

    ``compiled=False`` runs the same period loop as plain Python (slow: to trace a
    disagreement). Returns the :class:`~formation_lab.trace.Trace`
    :func:`formation_lab.simulation.simulate` returns.

    Raises
    ------
    formation_network.radio.RadioError
        For a delay or loss out of range.
    """
    radio = make_radio(scenario, delay_s, loss, seed)
    setup = make_setup(scenario, radio.max_delay_periods, loss, seed)
    work = make_work(scenario, setup)
    rec = make_record(setup)
    run = compiled_run() if compiled else fp.run_periods
    rows, end, robot, t_s = run(setup, work, rec)
    diverged = None
    if end:
        diverged = end_report(scenario, setup, work, rec, (end, robot, t_s))
        if end in (fast_plant.END_PHYSICS, fast_plant.END_SPEED):
            # The reference engine keeps no applied torque for the period it gave up in.
            rec.applied[rows - 1] = 0.0
            if scenario.torque_loop.at_robot:
                rec.torque[rows - 1] = 0.0
    return make_trace(scenario, setup, work, rec, rows, diverged)


def make_setup(scenario, delay_periods, loss, seed):
    """The :class:`~formation_lab.fast_periods.Setup` of ``scenario`` and its radio."""
    specs = scenario.robots
    gains = scenario.controller
    baseline = is_baseline(gains)
    dt = scenario.control_period_s
    bump = Bump(3 if baseline else gains.p)
    config = loop_config(specs[0], gains, dt) if not baseline else None
    pairs = [[scenario.pair(a.id, b.id) if a.id != b.id else None for b in specs]
             for a in specs]
    limits = scenario.divergence
    pi = {name: default for name, (default, _) in WheelSpeedPI.PARAMETERS.items()}

    def per_robot(values, dtype=float):
        return np.array(values, dtype=dtype)

    return fp.Setup(
        n_rows=scenario.n_periods + 1, dt=dt, substeps=scenario.substeps,
        h=dt / scenario.substeps,
        ids=per_robot([s.id for s in specs], np.int64),
        offset=per_robot([s.offset for s in specs]),
        plant=per_robot([s.physical.plant_constants() for s in specs]),
        torque_limit=per_robot([math.inf if s.torque_limit is None else s.torque_limit
                                for s in specs]),
        sanity=per_robot([s.torque_sanity_bound for s in specs]),
        rb=per_robot([(s.physical.r, s.physical.b) for s in specs]),
        rc=per_robot([s.comm_radius for s in specs]),
        drive=per_robot([fast_plant.DRIVE_TORQUE_LOOP if scenario.torque_loop.at_robot else
                         fast_plant.DRIVE_VELOCITY if s.output == 'velocity' else fast_plant.DRIVE_TORQUES
                         for s in specs], np.int64),
        pair_a=per_robot([[0.0 if p is None else p.a for p in row] for row in pairs]),
        pair_b=per_robot([[0.0 if p is None else p.b for p in row] for row in pairs]),
        ref=reference_table(scenario),
        law_kind=fp.BASELINE if baseline else fp.PAPER_LAW,
        base_kind=BASELINE_KINDS[baseline_type(gains)] if baseline else 0,
        k0=0.0 if baseline else gains.k0, k_phi=0.0 if baseline else gains.k_phi,
        l_diag=per_robot(BASELINE_STOPPING_GAINS if baseline else gains.L_diag),
        gamma=per_robot((1.0,) * 6 if baseline else gains.gamma_diag),
        p=bump.p, q=per_robot(bump.coefficients), bump_scale=bump.scale,
        base_gains=per_robot(gains_tuple(gains) if baseline else (0.0,) * 7),
        theta_true=per_robot([s.physical.true_theta() for s in specs]),
        mbar=per_robot([s.physical.mbar() for s in specs]),
        inv_gamma=per_robot([1.0 / g for g in ((1.0,) * 6 if baseline else gains.gamma_diag)]),
        lyapunov_on=not baseline,
        loop_hold=float(config['hold_s']) if config else 0.0,
        loop_bounds=per_robot([float(config[name]) if config else 0.0
                               for name in SET_POINT_BOUNDS]),
        theta0=per_robot([s.theta_hat0 for s in specs]),
        limits=per_robot(tuple(map(float, astuple(VelocityLimits())))),
        pi=per_robot([pi['kp'], pi['ki'], pi['torque_limit_nm'], pi['max_v'], pi['max_w']]),
        delay=int(delay_periods), loss=float(loss), seed=seed % 2 ** 64,
        hold_s=float(scenario.neighbour_hold_s),
        speed_bound=float(scenario.neighbour_speed_bound_mps),
        predict=bool(scenario.neighbour_prediction),
        max_speed=float(limits.max_speed_mps), max_yaw_rate=float(limits.max_yaw_rate_radps),
        timeout=COMMAND_TIMEOUT_PERIODS)


def make_work(scenario, setup):
    """The :class:`~formation_lab.fast_periods.Work` of a run's start."""
    n = len(setup.ids)
    ring = setup.delay + 1
    plants = [RobotPhysics(s.physical, *s.initial_pose, torque_limit=s.torque_limit)
              for s in scenario.robots]
    zeros = np.zeros
    return fp.Work(
        plant_state=np.array([(p.state.x, p.state.y, p.state.phi, p.state.omega_right,
                               p.state.omega_left) for p in plants]),
        own=zeros((n, 5)), hits=zeros(n, np.int64),
        phi_e=zeros(n), has_phi_e=zeros(n, bool), theta=setup.theta0.copy(),
        loop_cmd=zeros((n, 7)), loop_tk=zeros(n), loop_theta=setup.theta0.copy(),
        limiter=zeros((n, 4)), pi_state=zeros((n, 8)), wheel_set=zeros((n, 2)),
        held_k=zeros(n, np.int64), has_held=zeros(n, bool), held_tau=zeros((n, 2)),
        braking=zeros(n, bool),
        mem_has=zeros((n, n), bool), mem_t=zeros((n, n)), mem_state=zeros((n, n, 5)),
        mem_terms=zeros((n, n, 9)),
        up=zeros((ring, n, n), bool), sent_state=zeros((ring, n, 5)),
        sent_terms=zeros((ring, n, 9)),
        command=zeros((n, 4)))


def make_record(setup):
    """The empty :class:`~formation_lab.fast_periods.Record` of a run."""
    shape = (setup.n_rows, len(setup.ids))
    return fp.Record(
        *(np.zeros(shape) for _ in range(8)), heading_ref=np.zeros(setup.n_rows),
        lyapunov=np.zeros(setup.n_rows), theta_hat=np.zeros(shape + (6,)),
        torque=np.zeros(shape + (2,)), applied=np.zeros(shape + (2,)), info=np.zeros(16))


def end_report(scenario, setup, work, rec, end):
    """The ``diverged`` report of a run that ended early, worded as the reference
    engine words it."""
    end, robot, t_s = end
    info = rec.info
    report = {'robot': int(setup.ids[robot]), 't_s': t_s}
    if end == fast_plant.END_VIOLATION:
        neighbour = int(setup.ids[int(info[3])])
        report['reason'] = (f'safety violation: robot {report["robot"]} and robot '
                            f'{neighbour}: {beta_violation(info[1], info[2])}')
        report['kind'] = 'safety violation'
    elif end == fast_plant.END_NOT_FINITE:
        sent = tuple(float(v) for v in info[:int(info[-1])])
        report['reason'] = f'the law gave a non-finite command {sent} or estimate'
        report['kind'] = 'law error'
    elif end == fast_plant.END_SPEED:
        report['reason'] = absurd_speed(info[0], info[1], scenario.divergence)
    else:
        report['reason'] = physics_reason(setup, info, t_s - setup.dt)
    return report


def physics_reason(setup, info, t):
    """What :class:`robot_sim_node.physics.PhysicsError` says of the period from ``t``."""
    status = int(info[0])
    if status == TAU_RIGHT_NOT_FINITE:
        return f'tau_right must be finite, got {float(info[6])!r}'
    if status == TAU_LEFT_NOT_FINITE:
        return f'tau_left must be finite, got {float(info[7])!r}'
    if status == STATE_NOT_FINITE:
        return (f'integration diverged: state became non-finite in substep {int(info[1]) + 1} '
                f'of {setup.substeps} of the period from t = {t:.4f} s, which started at '
                f'v = {info[2]:.6g} m/s, w = {info[3]:.6g} rad/s '
                f'(first torques {info[4]:.6g}, {info[5]:.6g} N m; state left unchanged)')
    return (f'integration diverged: state became non-finite over dt = {float(setup.dt)!r} '
            f'with tau_right = {float(info[1])!r}, tau_left = {float(info[2])!r} '
            '(state left unchanged)')


def make_trace(scenario, setup, work, rec, rows, diverged):
    """The :class:`~formation_lab.trace.Trace` of the first ``rows`` periods."""
    specs = scenario.robots
    return Trace(
        robot_ids=tuple(s.id for s in specs),
        safety_radius=np.array([s.safety_radius for s in specs]),
        t=np.arange(rows) * setup.dt,
        **{name: getattr(rec, name)[:rows] for name in
           ('x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref', 'phi_e', 'heading_ref', 'theta_hat',
            'torque')},
        lyapunov=rec.lyapunov[:rows], theta_true=setup.theta_true,
        lyapunov_applies=setup.lyapunov_on and all(
            s.physical.d11 == s.physical.d22 for s in specs),
        torque_limit_hits=work.hits.copy(), sample_every=scenario.sample_every,
        diverged=diverged, applied_torque=rec.applied[:rows])
