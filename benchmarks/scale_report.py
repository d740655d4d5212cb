"""The report of the scale benchmark: ``report.md`` and its PNG plots, from the figures
bench_scale measured (see its docstring for the sections)."""

import datetime
import math
import os
import platform
import statistics
import subprocess
from pathlib import Path

import matplotlib.pyplot as plt

ROOT = Path(__file__).resolve().parents[1]
# Below this share of the configured control rate, realtime "falls below" it.
RATE_SHARE = 0.9
REALTIME_PERIOD_S = 0.02


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else math.nan


def _plot(path, title, xlabel, ylabel, series, log=False, hline=None):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, xs, ys, style in series:
        ax.plot(xs, ys, style, label=label)
    if hline is not None:
        ax.axhline(hline[0], color='k', linestyle=':', label=hline[1])
    if log:
        ax.set_xscale('log')
        ax.set_yscale('log')
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _machine():
    model = 'unknown CPU'
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return f'{platform.node()}, {os.cpu_count()} cores ({model}), {platform.platform()}'


def _commit():
    done = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', 'HEAD'],
                          capture_output=True, text=True, check=False)
    return done.stdout.strip() or 'unknown'


def _ms(value):
    return 'n/a' if value is None or math.isnan(value) else f'{value * 1e3:.3f}'


def _trial_cell(result):
    return f'failed (exit {result["exit"]}: {result["stderr_tail"].splitlines()[-1:]})'


def write_report(out, args, update, relay, lockstep, realtime, grid32, load_before, load_after,
                 seconds):
    lines = [
        '# Scale benchmark',
        '',
        f'`./scripts/bench scale` on '
        f'{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, '
        f'commit {_commit()}, {_machine()}. Load average (1, 5, 15 min) '
        f'{", ".join(f"{v:.1f}" for v in load_before)} before and '
        f'{", ".join(f"{v:.1f}" for v in load_after)} after; '
        f'the benchmark took {seconds / 60:.1f} min. '
        'A load average above the core count means other work shared the machine: every '
        'figure below is then pessimistic.',
        '',
        '## One controller update vs neighbours in range',
        '',
        'Both phases with exact derivatives, neighbours inside the bump band '
        '(`bench_core.neighbourhood`).',
        '',
        '| neighbours | median [ms] | p95 [ms] |', '|---|---|---|',
        *(f'| {n} | {_ms(med)} | {_ms(p95)} |' for n, med, p95 in update),
        '',
        '![controller update](controller_update.png)',
        '',
        '## Range relay: link decisions per period vs N',
        '',
        'One lockstep period of `RadioLinks` (decide every link from the true positions with the '
        'grid index, look up every robot\'s deliveries, forget the period), robots of a square '
        'formation 4 m apart (+-1 m), Rc = 6 m; messaging excluded. The N^2 column compares every '
        'robot with every other by `hears`, as the relay did before the grid.',
        '',
        '| robots | grid median [ms] | grid p95 [ms] | N^2 median [ms] | neighbours per robot |',
        '|---|---|---|---|---|',
        *(f'| {n} | {_ms(med)} | {_ms(p95)} | {_ms(brute)} | {nb:.1f} |'
          for n, med, p95, brute, nb in relay),
        '',
        '![relay filtering](relay_filtering.png)',
        '',
    ]
    _plot(out / 'controller_update.png', 'One control update (both phases)', 'neighbours in range',
          'time [ms]', [('median', [u[0] for u in update], [u[1] * 1e3 for u in update], 'o-'),
                        ('p95', [u[0] for u in update], [u[2] * 1e3 for u in update], 's--')])
    ns = [r[0] for r in relay]
    scale = relay[-1][1] / (ns[-1] * math.log(ns[-1]))
    _plot(out / 'relay_filtering.png', 'Relay link decisions per period', 'robots N', 'time [ms]',
          [('grid index, median', ns, [r[1] * 1e3 for r in relay], 'o-'),
           ('grid index, p95', ns, [r[2] * 1e3 for r in relay], 's--'),
           ('all pairs (N^2), median', ns, [r[3] * 1e3 for r in relay], '^-'),
           ('N log N (fitted at N = 200)', ns, [scale * n * math.log(n) * 1e3 for n in ns], 'k:')],
          log=True)

    lines += ['## End-to-end latency: state published -> torque computed from it', '']
    probed = [('lockstep, 4 robots, every node its own process', lockstep.get(('per-node', 4))),
              ('realtime at 50 Hz, 4 robots, every node its own process',
               realtime.get(('per-node', 4)))]
    lines += ['DDS source timestamps of a robot\'s `odom` and of the `cmd_wheel_torque` its '
              'controller computed from it, taken by a probe node in the trial\'s domain. '
              'Lockstep includes the two relay rounds of the period (the controller waits for '
              'its neighbours); realtime is the direct path (the controller runs on each new '
              'state with the latest neighbour terms).', '',
              '| trial | samples | median [ms] | p95 [ms] | p99 [ms] |',
              '|---|---|---|---|---|']
    series = []
    for label, result in probed:
        values = (result or {}).get('latency_s') or []
        lines.append(f'| {label} | {len(values)} | {_ms(percentile(values, 0.5))} | '
                     f'{_ms(percentile(values, 0.95))} | {_ms(percentile(values, 0.99))} |')
        if values:
            ordered = sorted(values)
            series.append((label.split(',')[0], [v * 1e3 for v in ordered],
                           [(i + 1) / len(ordered) for i in range(len(ordered))], '-'))
    if series:
        _plot(out / 'latency.png', 'State to torque latency (CDF)', 'latency [ms]', 'fraction',
              series)
        lines += ['', '![latency](latency.png)']
    lines += ['', '## Lockstep: simulated seconds per wall second vs N', '',
              f'{args.trial_seconds:g} s of trial (the first N robots of grid32, 20 ms period); '
              'the 32-robot point is the full grid32 trial below. "CPU" is the share of one core '
              'used by all of the trial\'s processes over the running part of the trial, '
              '"busiest" the process using most.', '',
              '| robots | processes | simulated s per wall s | start-up [s] | CPU [cores] '
              '| busiest process [cores] |',
              '|---|---|---|---|---|---|']
    plot_series = {}
    for (layout, n), result in sorted(lockstep.items(), key=lambda item: (item[0][0], item[0][1])):
        metrics = result.get('metrics')
        cpu = result.get('cpu', {})
        if metrics is None:
            lines.append(f'| {n} | {layout} | {_trial_cell(result)} | | | |')
            continue
        speed = metrics['duration_s'] / metrics['timing']['wall_time_s']
        plot_series.setdefault(layout, []).append((n, speed))
        lines.append(f'| {n} | {layout} ({metrics_processes(result)}) | {speed:.3f} | '
                     f'{result.get("startup_s", math.nan):.1f} | '
                     f'{cpu.get("total_cores", math.nan):.2f} | '
                     f'{cpu.get("busiest", "?")} {cpu.get("busiest_cores", math.nan):.2f} |')
    _plot(out / 'lockstep_speed.png', 'Lockstep speed', 'robots N', 'simulated s per wall s',
          [(f'processes: {layout}', [p[0] for p in pts], [p[1] for p in pts], 'o-')
           for layout, pts in plot_series.items()])
    lines += ['', '![lockstep speed](lockstep_speed.png)', '']

    lines += ['## Realtime: achieved control rate vs N', '',
              f'{args.realtime_seconds:g} s at 50 Hz (L = 2, 40 N m limits), the first N robots of '
              f'grid32, every node its own process, then every node in one process; each sweep '
              f'stops at the first N whose slowest robot falls below {RATE_SHARE:.0%} of 50 Hz. '
              'Neighbour age: how much older than the state the neighbour terms used '
              'were (p50 / p99). "machine" is how busy all cores were, this trial and any other '
              'work together.', '',
              '| robots | processes | control rate min / median [Hz] '
              '| neighbour age p50 / p99 [ms] | start-up [s] | CPU [cores] | machine busy '
              '| busiest process [cores] | outcome |',
              '|---|---|---|---|---|---|---|---|---|']
    rt_points = {}
    for (layout, n), result in realtime.items():
        metrics = result.get('metrics')
        cpu = result.get('cpu', {})
        if metrics is None:
            lines.append(f'| {n} | {layout} | {_trial_cell(result)} | | | | | | |')
            continue
        rates = sorted(metrics['timing']['control_rate_hz'].values())
        age = metrics['timing']['neighbour_age_s']
        rt_points.setdefault(layout, []).append(
            (n, rates[0], statistics.median(rates), cpu, result.get('startup_s', math.nan)))
        outcome = ('diverged at ' + f'{metrics["diverged"]["t_s"]:.1f} s' if metrics['diverged']
                   else f'{metrics["collisions"]} collision samples')
        lines.append(f'| {n} | {layout} ({metrics_processes(result)}) | {rates[0]:.1f} / '
                     f'{statistics.median(rates):.1f} | {_ms(age["p50"])} / {_ms(age["p99"])} | '
                     f'{result.get("startup_s", math.nan):.1f} | '
                     f'{cpu.get("total_cores", math.nan):.2f} of {os.cpu_count()} | '
                     f'{cpu.get("machine_busy", math.nan):.0%} | '
                     f'{cpu.get("busiest", "?")} {cpu.get("busiest_cores", math.nan):.2f} | '
                     f'{outcome} |')
    if rt_points:
        _plot(out / 'realtime_rate.png', 'Realtime control rate, slowest robot', 'robots N',
              'control rate [Hz]',
              [(f'processes: {layout}', [p[0] for p in pts], [p[1] for p in pts], 'o-')
               for layout, pts in rt_points.items()], hline=(50.0, 'configured 50 Hz'))
        lines += ['', '![realtime rate](realtime_rate.png)', '']
        for layout, pts in rt_points.items():
            lines += [f'Processes {layout}: ' + saturation_note(pts), '']

    lines += ['## 32 robots in lockstep, every node in one process', '']
    if grid32 is None:
        lines.append('Skipped (`--grid32-seconds 0`).')
    elif 'metrics' not in grid32:
        lines.append(_trial_cell(grid32))
    else:
        m = grid32['metrics']
        lines += [f'`scenarios/grid32_circle.yaml` for {m["duration_s"]:g} s: '
                  f'exit status {grid32["exit"]}, {m["collisions"]} collision samples, '
                  f'diverged: {m["diverged"]}, minimum clearance {m["min_clearance_m"]:.3f} m, '
                  f'final position error {m["final_position_error_m"]:.3f} m, '
                  f'{m["duration_s"] / m["timing"]["wall_time_s"]:.3f} simulated s per wall s '
                  f'({m["timing"]["wall_time_s"]:.0f} s wall, '
                  f'start-up {grid32.get("startup_s", math.nan):.0f} s).',
                  '']
        for name in ('paths', 'clearance', 'errors'):
            if (out / 'grid32' / f'{name}.png').exists():
                lines.append(f'![grid32 {name}](grid32/{name}.png)')
    (out / 'report.md').write_text('\n'.join(lines) + '\n')


def metrics_processes(result):
    return result.get('provenance', {}).get('processes', '?')


def saturation_note(points):
    """Sentences on what saturates at the largest N measured."""
    n, slowest, _, cpu, startup = points[-1]
    below = slowest < RATE_SHARE / REALTIME_PERIOD_S
    text = (f'At {n} robots the slowest robot ran at {slowest:.1f} Hz '
            f'({"below" if below else "still above"} {RATE_SHARE:.0%} of the rate), '
            f'the trial using {cpu.get("total_cores", math.nan):.2f} of {os.cpu_count()} cores '
            f'while the machine was {cpu.get("machine_busy", math.nan):.0%} busy; busiest process '
            f'{cpu.get("busiest", "?")} at {cpu.get("busiest_cores", math.nan):.2f} cores; '
            f'start-up '
            f'{startup:.1f} s (at {points[0][0]} robots: {points[0][4]:.1f} s). ')
    if cpu.get('machine_busy', 0.0) >= 0.9:
        text += ('The CPUs are saturated: every message is one Python callback (an executor '
                 'wake-up), about 9 N per period in all, 2 N of them in the relay')
        text += (', with the rest of the machine\'s load taking its share.'
                 if cpu.get('total_cores', 0.0) < 0.8 * os.cpu_count() else '.')
    elif cpu.get('busiest_cores', 0.0) >= 0.9:
        text += ('One process is saturated: its single executor thread handles every callback '
                 'it gets.')
    else:
        text += ('Neither the CPUs nor one process are saturated: the scheduling latency of '
                 'many processes waking each period is what limits the rate.')
    return text
