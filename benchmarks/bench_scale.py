"""Scale benchmark (issue 6): what N this runs at and what each part costs as N grows.

Writes ``report.md`` and PNG plots to ``--out`` (default ``out/bench_scale``; the
report is written by ``scale_report``); asserts nothing. Sections:

- one controller update (both phases) vs the number of neighbours in range, 1-30;
- the range relay's link decisions per lockstep period vs N, 4-200 robots (grid
  index, and the N^2 comparison it replaced), messaging excluded;
- end-to-end latency from a state being published to the torque computed from it
  (DDS source timestamps of ``odom`` and ``cmd_wheel_torque``, seen by a probe);
- lockstep simulated seconds per wall second vs N, every node its own process and
  every node in one process;
- realtime achieved control rate vs N, every node its own process, up to the first
  N below 90 % of the configured rate, with the CPU share of the whole trial and of
  its busiest process and the start-up time (process start, configuration,
  discovery);
- the 32-robot scenario in lockstep, every node in one process: its metrics and plots.

Trials are real runs of the trial runner, on subsets of ``scenarios/grid32_circle``
(constant density: the first N robots of the 4 x 8 grid). Figures depend on the
machine's load: the report records the load average before and after.
"""

import argparse
import json
import math
import os
import random
import shutil
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
import yaml
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from bench_core import bench_update
from formation_common import names
from formation_network.radio import RadioLinks, hears
from scale_report import RATE_SHARE, REALTIME_PERIOD_S, write_report

ROOT = Path(__file__).resolve().parents[1]
GRID32 = ROOT / 'scenarios' / 'grid32_circle.yaml'
CLK_TCK = os.sysconf('SC_CLK_TCK')


# --- ROS-free parts -----------------------------------------------------------------

def controller_update(neighbours, repeats):
    """``[(n, median s, p95 s)]`` of one robot's full control update."""
    return [(n, *bench_update(n, repeats)) for n in neighbours]


def formation_positions(n, rng, spacing=4.0, jitter=1.0):
    """``n`` robots of a square formation of constant density (grid32's spacing)."""
    cols = math.ceil(math.sqrt(n))
    return {rid: (spacing * (rid % cols) + rng.uniform(-jitter, jitter),
                  spacing * (rid // cols) + rng.uniform(-jitter, jitter)) for rid in range(n)}


def relay_cycle(links, ids, k, positions):
    """One lockstep period of the relay's link work: decide, look up, forget."""
    links.decide(k, positions)
    for rid in ids:
        links.deliveries(rid, k)
    links.forget_before(k)


def brute_force_cycle(ids, positions, radius):
    """The same decisions by comparing every robot with every other."""
    for i in ids:
        [j for j in ids if j != i and hears(positions[i], positions[j], radius[i])]


def relay_filtering(sizes, cycles):
    """``[(N, grid median s, grid p95 s, N^2 median s, mean neighbours)]`` per period."""
    out = []
    for n in sizes:
        rng = random.Random(n)
        radius = {rid: 6.0 for rid in range(n)}
        ids = sorted(radius)
        links = RadioLinks(radius, period=0.02)
        grid, brute = [], []
        heard = 0
        for k in range(cycles):
            positions = formation_positions(n, rng)
            start = time.perf_counter()
            relay_cycle(links, ids, k, positions)
            grid.append(time.perf_counter() - start)
            heard += sum(len(links.deliveries(rid, k)) for rid in ids)
            if k < max(5, cycles // (1 + n // 20)):
                start = time.perf_counter()
                brute_force_cycle(ids, positions, radius)
                brute.append(time.perf_counter() - start)
        grid.sort()
        out.append((n, statistics.median(grid), grid[int(0.95 * len(grid))],
                    statistics.median(brute), heard / cycles / n))
    return out


# --- trials ---------------------------------------------------------------------------

def grid_scenario(path, n, seconds, realtime):
    """The first ``n`` robots of grid32, for ``seconds``; realtime: L = 2, 40 N m."""
    data = yaml.safe_load(GRID32.read_text())
    data['name'] = f'grid{n}'
    data['robots'] = data['robots'][:n]
    data['duration_s'] = seconds
    if realtime:
        data['controller']['L_diag'] = [2.0, 2.0]
        data['robot_defaults']['torque_limit_nm'] = 40.0
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _cpu_ticks(marker):
    """``{pid: (label, utime + stime ticks)}`` of the processes naming ``marker``."""
    out = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            cmdline = Path(f'/proc/{entry}/cmdline').read_bytes().split(b'\0')
            if not any(marker.encode() in word for word in cmdline):
                continue
            fields = Path(f'/proc/{entry}/stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        words = [w.decode(errors='replace') for w in cmdline if w]
        label = _process_label(words)
        for word in words:
            if word.startswith('__ns:='):
                label += ' ' + word[len('__ns:='):]
        out[int(entry)] = (label, int(fields[11]) + int(fields[12]))
    return out


def _machine_ticks():
    """``(busy, total)`` CPU ticks of the whole machine since boot (/proc/stat)."""
    values = [int(v) for v in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
    idle = values[3] + values[4]   # idle, iowait
    return sum(values) - idle, sum(values)


def _process_label(words):
    # Console scripts run as "python SCRIPT ...", the runner as "python -m MODULE ...".
    if Path(words[0]).name.startswith('python') and len(words) > 1:
        return words[2] if words[1] == '-m' and len(words) > 2 else Path(words[1]).name
    return Path(words[0]).name


class Probe:
    """A node in the trial's domain taking the DDS source timestamps of each robot's
    ``odom`` and ``cmd_wheel_torque``."""

    def __init__(self, domain_id, robot_ids):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('bench_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # Volatile: only what is published while the probe listens.
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.states = {rid: [] for rid in robot_ids}     # (stamp t, source ns)
        self.commands = {rid: [] for rid in robot_ids}
        for rid in robot_ids:
            self.node.create_subscription(
                Odometry, names.robot_topic(rid, names.ODOM),
                lambda msg, info, rid=rid: self.states[rid].append(
                    (_seconds(msg.header.stamp), info['source_timestamp'])), qos)
            self.node.create_subscription(
                JointState, names.robot_topic(rid, names.CMD_WHEEL_TORQUE),
                lambda msg, info, rid=rid: self.commands[rid].append(
                    (_seconds(msg.header.stamp), info['source_timestamp'])), qos)

    def spin(self, seconds):
        self.executor.spin_once(timeout_sec=seconds)

    def latencies(self, lockstep):
        """Seconds from a state's publication to that of the torque computed from it.

        Lockstep: the command stamped for the state's period. Realtime (the
        controller runs on each new state of its own): the latest state published
        before the command.
        """
        out = []
        for rid, states in self.states.items():
            if lockstep:
                published = dict(states)
                out += [(ns - published[t]) * 1e-9 for t, ns in self.commands[rid]
                        if t in published]
            else:
                times = sorted(ns for _, ns in states)
                i = 0
                for _, ns in sorted(self.commands[rid], key=lambda c: c[1]):
                    while i + 1 < len(times) and times[i + 1] <= ns:
                        i += 1
                    if times and times[i] <= ns:
                        out.append((ns - times[i]) * 1e-9)
        return out

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def run_trial(scenario, out, *, realtime=False, processes='per-node', probe=False):
    """One runner trial; its metrics, the steady-state CPU shares, start-up time and
    (``probe``) the state-to-torque latencies."""
    domain = random.Random().randrange(101, 201)
    command = [sys.executable, '-m', 'formation_trials.programs.run', str(scenario),
               '--out', str(out), '--domain-id', str(domain), '--processes', str(processes)]
    # Without the collision monitor: the cost of the trial's own nodes, as in the tables.
    command += ['--realtime', '--no-collision-monitor'] if realtime else []
    ids = [r['id'] for r in yaml.safe_load(scenario.read_text())['robots']]
    listener = Probe(domain, ids) if probe else None
    started = time.monotonic()
    runner = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines, first_progress = [], []

    def read():
        for line in runner.stderr:
            lines.append(line)
            if not first_progress and 't =' in line and 'trial s per wall s' in line:
                first_progress.append(time.monotonic())
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    window = None   # ((time, ticks) at the start of the trial, the latest (time, ticks))
    while runner.poll() is None:
        if listener:
            listener.spin(0.05)
        else:
            time.sleep(0.05)
        if first_progress and (window is None or time.monotonic() - window[1][0] > 0.5):
            snapshot = (time.monotonic(), _cpu_ticks(str(out)), _machine_ticks())
            # Stop updating once processes start leaving: that is the shutdown.
            if window is None:
                window = (snapshot, snapshot)
            elif set(window[0][1]) <= set(snapshot[1]):
                window = (window[0], snapshot)
    reader.join(5.0)
    result = {'exit': runner.returncode, 'wall_s': time.monotonic() - started,
              'stderr_tail': ''.join(lines[-3:]).strip()}
    if first_progress:
        result['startup_s'] = first_progress[0] - started
    if window and window[1][0] > window[0][0]:
        span = window[1][0] - window[0][0]
        per_process = {pid: (label, (window[1][1][pid][1] - ticks) / CLK_TCK / span)
                       for pid, (label, ticks) in window[0][1].items() if pid in window[1][1]}
        busiest = max(per_process.values(), key=lambda item: item[1], default=('none', 0.0))
        busy = [b - a for a, b in zip(window[0][2], window[1][2])]
        result['cpu'] = {'total_cores': sum(share for _, share in per_process.values()),
                         'busiest': busiest[0], 'busiest_cores': busiest[1],
                         'machine_busy': busy[0] / max(busy[1], 1),
                         'processes': len(per_process), 'window_s': span}
    for name in ('metrics', 'provenance'):
        file = Path(out) / f'{name}.json'
        if file.exists():
            result[name] = json.loads(file.read_text())
    if listener:
        result['latency_s'] = listener.latencies(lockstep=not realtime)
        listener.close()
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=ROOT / 'out' / 'bench_scale')
    parser.add_argument('--repeats', type=int, default=1000, help='controller updates per point')
    parser.add_argument('--cycles', type=int, default=200, help='relay periods per point')
    parser.add_argument('--trial-seconds', type=float, default=2.0,
                        help='trial time of each lockstep sweep trial')
    parser.add_argument('--realtime-seconds', type=float, default=8.0,
                        help='trial time of each realtime sweep trial')
    parser.add_argument('--lockstep-sizes', default='4,8,16', help='N of the lockstep sweeps')
    parser.add_argument('--realtime-sizes', default='4,8,16,32',
                        help='N of the realtime sweep (it stops at the first below the rate)')
    parser.add_argument('--grid32-seconds', type=float, default=60.0,
                        help='trial time of the 32-robot lockstep trial (0: skip it)')
    args = parser.parse_args()
    out = args.out
    if out.exists():
        shutil.rmtree(out)
    (out / 'trials').mkdir(parents=True)
    # The probe joins the trials' domains on this machine only, as the runner does.
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    load_before = os.getloadavg()
    began = time.monotonic()
    say = lambda text: print(f'bench scale: {text}', file=sys.stderr, flush=True)

    say('controller update vs neighbours')
    update = controller_update([1, 2, 4, 8, 12, 16, 20, 25, 30], args.repeats)
    say('relay link decisions vs N')
    relay = relay_filtering([4, 8, 16, 32, 50, 100, 150, 200], args.cycles)

    lockstep = {}
    for layout in ('per-node', 'one'):
        for n in (int(v) for v in args.lockstep_sizes.split(',')):
            say(f'lockstep, {n} robots, processes {layout}')
            path = grid_scenario(out / 'trials' / f'lock-{layout}-{n}.yaml', n,
                                 args.trial_seconds, False)
            lockstep[layout, n] = run_trial(path, out / 'trials' / f'lock-{layout}-{n}',
                                            processes=layout,
                                            probe=(layout == 'per-node' and n == 4))
    realtime = {}
    for layout in ('per-node', 'one'):
        for n in (int(v) for v in args.realtime_sizes.split(',')):
            say(f'realtime, {n} robots, processes {layout}')
            path = grid_scenario(out / 'trials' / f'rt-{layout}-{n}.yaml', n,
                                 args.realtime_seconds, True)
            realtime[layout, n] = result = run_trial(
                path, out / 'trials' / f'rt-{layout}-{n}', realtime=True, processes=layout,
                probe=(layout == 'per-node' and n == 4))
            timing = result.get('metrics', {}).get('timing', {})
            rates = list(timing.get('control_rate_hz', {}).values())
            if not rates or min(rates) < RATE_SHARE / REALTIME_PERIOD_S:
                break
    grid32 = None
    if args.grid32_seconds > 0:
        say(f'grid32, {args.grid32_seconds:g} s lockstep, every node in one process')
        path = out / 'grid32_circle.yaml'
        data = yaml.safe_load(GRID32.read_text())
        data['duration_s'] = args.grid32_seconds
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        grid32 = run_trial(path, out / 'grid32', processes='one')
        if 'metrics' in grid32:
            lockstep['one', 32] = grid32
    load_after = os.getloadavg()
    write_report(out, args, update, relay, lockstep, realtime, grid32, load_before, load_after,
                 time.monotonic() - began)
    say(f'report in {out / "report.md"}')


if __name__ == '__main__':
    main()
