"""reference_generator.trajectories: analytic derivatives, speed bounds, config parsing."""

import math
import re

import pytest

from reference_generator.trajectories import (
    Circle, FigureEight, Line, ReferenceSample, Sine, Trajectory, TrajectoryError, from_config)

# Step for the central differences: truncation (~h^2) and rounding (~eps / h) both
# stay far below the 1e-6 tolerance for the O(1) parameters used here.
H = 1e-5
REL = 1e-6

TRAJECTORIES = {
    'circle_ccw': Circle((1.0, -2.0), 2.0, 1.5),
    'circle_cw': Circle((0.0, 0.0), 0.8, -0.6),
    'line': Line((3.0, 1.0), (-0.4, 0.3)),
    'sine': Sine((0.5, -1.0), 0.7, 1.2, 1.1),
    'sine_backwards': Sine((0.0, 0.0), -0.5, -0.8, 2.3),
    'figure_eight': FigureEight((2.0, 1.0), 1.5, 4.0),
}
TIMES = [0.0, 0.37, 1.0471975511965976, 2.9, 5.1, 13.7]


def _period(trajectory: Trajectory) -> float:
    if isinstance(trajectory, Circle):
        return 2.0 * math.pi * trajectory.radius / abs(trajectory.speed)
    if isinstance(trajectory, Sine):
        return 2.0 * math.pi / abs(trajectory.omega)
    if isinstance(trajectory, FigureEight):
        return trajectory.period
    return 1.0


def _close(actual: float, expected: float, scale: float) -> bool:
    """Relative error ~REL, measured against the size of the vector/quantity."""
    return abs(actual - expected) <= REL * max(abs(expected), scale, 1e-3)


def _central(f, t: float) -> float:
    return (f(t + H) - f(t - H)) / (2.0 * H)


@pytest.mark.parametrize('name', sorted(TRAJECTORIES))
@pytest.mark.parametrize('t', TIMES)
@pytest.mark.parametrize('order', [1, 2, 3])
def test_derivatives_match_finite_differences(name, t, order):
    trajectory = TRAJECTORIES[name]
    exact = trajectory.derivatives(t)[order]
    scale = math.hypot(*exact)
    for axis in (0, 1):
        numeric = _central(lambda s: trajectory.derivatives(s)[order - 1][axis], t)
        assert _close(exact[axis], numeric, scale), (order, axis, exact[axis], numeric)


def _unwrapped_phi_rate(trajectory: Trajectory, t: float) -> float:
    # phi lives in (-pi, pi]: a step across the branch cut must count as a small turn.
    step = trajectory.sample(t + H).phi - trajectory.sample(t - H).phi
    return math.remainder(step, 2.0 * math.pi) / (2.0 * H)


@pytest.mark.parametrize('name', sorted(TRAJECTORIES))
@pytest.mark.parametrize('t', TIMES)
def test_heading_and_speed_derivatives_match_finite_differences(name, t):
    trajectory = TRAJECTORIES[name]
    sample = trajectory.sample(t)
    angular_scale = trajectory.max_speed / trajectory.min_speed / _period(trajectory)
    checks = {
        'phi_dot': (sample.phi_dot, _unwrapped_phi_rate(trajectory, t)),
        'phi_ddot': (sample.phi_ddot, _central(lambda s: trajectory.sample(s).phi_dot, t)),
        'u_dot': (sample.u_dot, _central(lambda s: trajectory.sample(s).u, t)),
        'u_ddot': (sample.u_ddot, _central(lambda s: trajectory.sample(s).u_dot, t)),
    }
    for what, (exact, numeric) in checks.items():
        assert _close(exact, numeric, angular_scale), (what, exact, numeric)


@pytest.mark.parametrize('name', sorted(TRAJECTORIES))
@pytest.mark.parametrize('t', TIMES)
def test_sample_repeats_derivatives_and_defines_phi_and_u(name, t):
    trajectory = TRAJECTORIES[name]
    sample = trajectory.sample(t)
    (x, y), (vx, vy), (ax, ay), (jx, jy) = trajectory.derivatives(t)
    assert (sample.t, sample.x, sample.y, sample.vx, sample.vy) == (t, x, y, vx, vy)
    assert (sample.ax, sample.ay, sample.jx, sample.jy) == (ax, ay, jx, jy)
    assert sample.phi == math.atan2(vy, vx) or sample.phi == math.pi
    assert -math.pi < sample.phi <= math.pi
    assert sample.u == math.hypot(vx, vy)
    assert sample.u > 0.0


def test_phi_is_pi_not_minus_pi_on_the_branch_cut():
    sample = Line((0.0, 0.0), (-1.0, -0.0)).sample(0.0)
    assert sample.phi == math.pi


def test_straight_line_has_no_turning_and_constant_speed():
    sample = Line((0.0, 0.0), (3.0, -4.0)).sample(2.0)
    assert (sample.x, sample.y) == (6.0, -8.0)
    assert sample.u == 5.0
    assert (sample.phi_dot, sample.phi_ddot, sample.u_dot, sample.u_ddot) == (0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize('speed', [1.5, -1.5])
def test_circle_turns_at_constant_rate(speed):
    circle = Circle((0.0, 0.0), 2.0, speed)
    sample = circle.sample(0.9)
    assert sample.phi_dot == pytest.approx(speed / 2.0, rel=1e-12)
    assert sample.u == pytest.approx(1.5, rel=1e-12)
    for rate in (sample.phi_ddot, sample.u_dot, sample.u_ddot):
        assert abs(rate) < 1e-12


@pytest.mark.parametrize('name', sorted(TRAJECTORIES))
def test_speed_bounds_match_dense_sampling(name):
    trajectory = TRAJECTORIES[name]
    period = _period(trajectory)
    n = 20000
    speeds = [math.hypot(*trajectory.derivatives(0.123 + period * k / n)[1]) for k in range(n + 1)]
    assert 0.0 < trajectory.min_speed <= trajectory.max_speed
    assert max(speeds) <= trajectory.max_speed * (1.0 + 1e-12)
    assert min(speeds) >= trajectory.min_speed * (1.0 - 1e-12)
    assert max(speeds) == pytest.approx(trajectory.max_speed, rel=1e-6)
    assert min(speeds) == pytest.approx(trajectory.min_speed, rel=1e-6)


def test_figure_eight_speed_bounds_are_the_closed_forms():
    eight = FigureEight((0.0, 0.0), 2.0, 5.0)
    w = 2.0 * math.pi / 5.0
    assert eight.max_speed == pytest.approx(2.0 * w * math.sqrt(2.0), rel=1e-15)
    assert eight.min_speed == pytest.approx(2.0 * w * math.sqrt(7.0) / 4.0, rel=1e-15)


def test_repr_shows_the_parameters_only():
    assert repr(Circle((0, 0), 1, 2)) == 'Circle(center=(0.0, 0.0), radius=1.0, speed=2.0)'
    assert (repr(FigureEight((1, 2), 3, 4))
            == 'FigureEight(center=(1.0, 2.0), size=3.0, period=4.0)')
    assert repr(Line((0, 0), (1, 0))) == 'Line(start=(0.0, 0.0), velocity=(1.0, 0.0))'
    assert (repr(Sine((0, 0), 1, 2, 3))
            == 'Sine(start=(0.0, 0.0), vx=1.0, amplitude=2.0, omega=3.0)')


def test_trajectories_and_samples_are_immutable():
    circle = Circle((0.0, 0.0), 1.0, 1.0)
    with pytest.raises(AttributeError):
        circle.radius = 2.0
    with pytest.raises(AttributeError):
        circle.sample(0.0).u = 2.0
    assert isinstance(circle.sample(0.0), ReferenceSample)


# --- constructor validation -------------------------------------------------------

@pytest.mark.parametrize('build, fragment', [
    (lambda: Circle((0.0, 0.0), 1.0, 0.0), 'Assumption 1.5'),
    (lambda: Circle((0.0, 0.0), 0.0, 1.0), 'radius must be > 0'),
    (lambda: Circle((0.0, 0.0), -1.0, 1.0), 'radius must be > 0'),
    (lambda: Circle((0.0, math.nan), 1.0, 1.0), 'center[1] must be finite'),
    (lambda: Circle((0.0, 0.0), 1.0, math.inf), 'speed must be finite'),
    (lambda: Circle((0.0, 0.0, 0.0), 1.0, 1.0), 'center must have length 2'),
    (lambda: Circle((0.0, 0.0), 1e-300, 1e300), 'overflow'),
    (lambda: Line((0.0, 0.0), (0.0, 0.0)), 'Assumption 1.5'),
    (lambda: Line((0.0, 0.0), (1e-200, 0.0)), 'Assumption 1.5'),
    (lambda: Line((0.0, 0.0), (1e200, 0.0)), 'overflow'),
    (lambda: Line((0.0, 0.0), 1.0), 'velocity must be a list'),
    (lambda: Sine((0.0, 0.0), 0.0, 1.0, 1.0), 'Assumption 1.5'),
    (lambda: Sine((0.0, 0.0), 1.0, 1.0, 1e200), 'overflow'),
    (lambda: Sine((0.0, 0.0), 1.0, True, 1.0), 'amplitude must be a number'),
    (lambda: FigureEight((0.0, 0.0), 0.0, 1.0), 'size must be > 0'),
    (lambda: FigureEight((0.0, 0.0), 1.0, 0.0), 'period must be > 0'),
    (lambda: FigureEight((0.0, 0.0), 1.0, math.inf), 'period must be finite'),
    (lambda: FigureEight((0.0, 0.0), 1e-200, 1e200), 'Assumption 1.5'),
])
def test_constructors_refuse_bad_parameters(build, fragment):
    with pytest.raises(TrajectoryError, match=re.escape(fragment)):
        build()


def test_trajectory_error_is_a_value_error():
    assert issubclass(TrajectoryError, ValueError)


# --- from_config ------------------------------------------------------------------

GOOD_CONFIGS = {
    'circle': ({'type': 'circle', 'center_m': [1, 2], 'radius_m': 3.0, 'speed_mps': -0.5},
               Circle((1.0, 2.0), 3.0, -0.5)),
    'line': ({'type': 'line', 'start_m': [0.0, 1.0], 'velocity_mps': [0.3, -0.2]},
             Line((0.0, 1.0), (0.3, -0.2))),
    'sine': ({'type': 'sine', 'start_m': [0, 0], 'vx_mps': 0.4, 'amplitude_m': 1,
              'omega_radps': 0.5}, Sine((0.0, 0.0), 0.4, 1.0, 0.5)),
    'figure_eight': ({'type': 'figure_eight', 'center_m': [0.0, 0.0], 'size_m': 2.0,
                      'period_s': 30}, FigureEight((0.0, 0.0), 2.0, 30.0)),
}


@pytest.mark.parametrize('kind', sorted(GOOD_CONFIGS))
def test_from_config_builds_each_type(kind):
    config, expected = GOOD_CONFIGS[kind]
    built = from_config(config)
    assert built == expected
    assert built.sample(1.5) == expected.sample(1.5)


_DROP = object()


def _with(kind: str, **changes) -> dict:
    config = dict(GOOD_CONFIGS[kind][0])
    for key, value in changes.items():
        if value is _DROP:
            del config[key]
        else:
            config[key] = value
    return config


@pytest.mark.parametrize('config, fragments', [
    ('not a mapping', ['mapping']),
    ({'center_m': [0, 0], 'radius_m': 1, 'speed_mps': 1}, ["'type'"]),
    (_with('circle', type='ellipse'), ['ellipse', 'circle', 'figure_eight']),
    (_with('circle', type=['circle']), ["'type'"]),
    (_with('circle', radius=1.0), ['unknown', 'radius']),
    (_with('line', start_m=_DROP), ['missing', 'start_m']),
    (_with('sine', omega_radps=_DROP, vx_mps=_DROP), ['missing', 'vx_mps', 'omega_radps']),
    (_with('circle', radius_m='1.0'), ['radius_m', 'number']),
    (_with('circle', speed_mps=None), ['speed_mps', 'number']),
    (_with('circle', speed_mps=True), ['speed_mps', 'number']),
    (_with('line', velocity_mps=[True, 0.0]), ['velocity_mps[0]', 'number']),
    (_with('figure_eight', period_s=math.nan), ['period_s', 'finite']),
    (_with('sine', amplitude_m=-math.inf), ['amplitude_m', 'finite']),
    (_with('line', start_m=[0.0, math.inf]), ['start_m[1]', 'finite']),
    (_with('circle', center_m=[0.0]), ['center_m', 'length 2']),
    (_with('line', velocity_mps=[1.0, 0.0, 0.0]), ['velocity_mps', 'length 2']),
    (_with('figure_eight', center_m='00'), ['center_m', 'list']),
    (_with('figure_eight', center_m={'x': 0, 'y': 0}), ['center_m', 'list']),
    (_with('circle', radius_m=0.0), ['radius_m', '> 0']),
    (_with('circle', speed_mps=0.0), ['circle', 'Assumption 1.5', 'speed']),
    (_with('line', velocity_mps=[0.0, 0.0]), ['line', 'Assumption 1.5', 'velocity']),
    (_with('sine', vx_mps=0), ['sine', 'Assumption 1.5', 'vx']),
    (_with('figure_eight', size_m=0.0), ['size_m', '> 0']),
    (_with('figure_eight', period_s=-1.0), ['period_s', '> 0']),
])
def test_from_config_refuses_bad_configs(config, fragments):
    with pytest.raises(TrajectoryError) as info:
        from_config(config)
    for fragment in fragments:
        assert fragment in str(info.value), (fragment, str(info.value))
