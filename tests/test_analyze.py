"""analyze: the analysis of a bag made from the centralized simulation (lockstep and
realtime, lossless and with lost links, complete and lacking topics), of a simulate
output directory, and bad input refused in one line."""

import json

import numpy as np
import pytest

from formation_lab.scenario import load_scenario
from formation_lab.simulation import simulate
from formation_trials import analyze
from formation_trials.programs import analyze as analyze_program
from formation_tools.bag import BagWriter
from formation_trials.trial_figures import link_status, links
from trial_checks import EXCHANGE, short_scenario, write_bag_of_simulation


def test_analysis_of_a_bag_equals_the_simulation_it_holds(simulated_bag, tmp_path):
    path, _, trace = simulated_bag
    out = tmp_path / 'analysis'
    assert analyze_program.main([str(path), '--out', str(out)]) == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    result = analyze.analyse_bag(path)
    assert np.array_equal(result.trace.x, trace.x) and np.array_equal(result.trace.y, trace.y)
    assert np.array_equal(result.trace.theta_hat, trace.theta_hat)
    assert metrics['periods'] == len(trace.t)
    assert metrics['min_clearance_m'] == pytest.approx(float(np.min(
        [np.hypot(trace.x[:, i] - trace.x[:, j], trace.y[:, i] - trace.y[:, j]) - 2.0
         for i in range(4) for j in range(i + 1, 4)])), abs=0)
    for name in ('metrics.json', 'samples.csv', 'paths.png', 'errors.png', 'clearance.png',
                 'torques.png', 'parameters.png', 'formation.png', 'comm_graph.png',
                 'animation.gif', 'provenance.json', 'scenario.yaml'):
        assert (out / name).stat().st_size > 0, name
    assert (out / 'animation.gif').read_bytes()[:6] == b'GIF89a'


def test_the_communication_graph_tells_lost_links_from_delivered_ones(simulated_bag, tmp_path):
    """Who heard whom comes from the relay's deliveries recorded in the bag; a bag
    without them (or a centralized simulation) shows the links in range."""
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    scenario = load_scenario(scenario_path)
    radii = [spec.comm_radius for spec in scenario.robots]
    ids = [spec.id for spec in scenario.robots]
    trace = simulate(scenario)

    def by_id(pairs):
        return {(ids[j], ids[i]) for j, i in pairs}

    in_range = {k: by_id(links(trace, radii, k)) for k in range(len(trace.t))}
    lost = {(3, *sorted(in_range[3])[0]), (3, *sorted(in_range[3])[-1]),
            (7, *sorted(in_range[7])[1])}
    write_bag_of_simulation(tmp_path / 'bag', scenario_path, lost=lost)
    result = analyze.analyse_bag(tmp_path / 'bag')
    assert sorted(result.heard) == list(range(len(trace.t)))
    for k in range(len(trace.t)):
        delivered, missing = link_status(result.trace, radii, k, result.heard)
        assert by_id(missing) == {(j, i) for kk, j, i in lost if kk == k}
        assert by_id(delivered) == in_range[k] - by_id(missing)
    assert analyze_program.main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'),
                         '--no-animation']) == 0
    assert (tmp_path / 'out' / 'comm_graph.png').stat().st_size > 0
    assert analyze.analyse_bag(simulated_bag[0]).heard is None
    assert link_status(trace, radii, 3) == (links(trace, radii, 3), [])


def test_realtime_bag_is_sampled_by_receive_time(tmp_path):
    """As the runner files a realtime trial: each period from what was stamped for it,
    made a row once a message received ROW_LAG_S after it is read, the rest at the
    bag's end; here every period arrives 20 ms after the one before."""
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    trace = write_bag_of_simulation(tmp_path / 'bag', scenario_path, mode='realtime')
    result = analyze.analyse_bag(tmp_path / 'bag')
    assert result.mode == 'realtime'
    assert np.array_equal(result.trace.x, trace.x)


def test_analysis_of_a_simulate_output_directory(tmp_path):
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    from formation_trials.programs.simulate import main as simulate_main
    assert simulate_main([str(scenario_path), '--out', str(tmp_path / 'sim'), '--quiet']) == 0
    assert analyze_program.main([str(tmp_path / 'sim'), '--out', str(tmp_path / 'again'),
                         '--no-animation']) == 0
    assert (json.loads((tmp_path / 'sim' / 'metrics.json').read_text())
            == json.loads((tmp_path / 'again' / 'metrics.json').read_text()))


def one_error_line(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('analyze: '), err
    assert 'Traceback' not in err
    return lines[0]


def test_bad_sources_get_one_line_and_status_2(simulated_bag, tmp_path, capsys):
    path, _, _ = simulated_bag
    out = str(tmp_path / 'out')
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    noise = tmp_path / 'noise.mcap'
    noise.write_bytes(np.random.default_rng(1).bytes(5000))
    text = tmp_path / 'notes.txt'
    text.write_text('not a bag\n')
    truncated = tmp_path / 'truncated'
    truncated.mkdir()
    (truncated / 'metadata.yaml').write_bytes((path / 'metadata.yaml').read_bytes())
    data = (path / 'bag.mcap').read_bytes()
    (truncated / 'bag.mcap').write_bytes(data[:len(data) // 2])
    (tmp_path / 'nothing').mkdir()
    (tmp_path / 'no_bag').mkdir()
    (tmp_path / 'no_bag' / 'provenance.json').write_text(json.dumps({'mode': 'lockstep'}))
    cases = {
        'missing': tmp_path / 'absent',
        'empty file': empty,
        'random bytes': noise,
        'not a bag': text,
        'truncated': truncated,
        'empty directory': tmp_path / 'nothing',
        'trial run with --no-bag': tmp_path / 'no_bag',
    }
    said = {}
    for label, source in cases.items():
        assert analyze_program.main([str(source), '--out', out]) == 2, label
        said[label] = one_error_line(capsys)
    print('\n' + '\n'.join(f'{label}: {line}' for label, line in said.items()))


def test_bag_without_scenario_asks_for_one(tmp_path, capsys):
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/reference', 'formation_interfaces/msg/ReferenceSample', [EXCHANGE])
    writer.close()
    assert analyze_program.main([str(tmp_path / 'bag'), '--out', str(tmp_path / 'out')]) == 2
    assert '--scenario' in one_error_line(capsys)


def test_bag_lacking_topics_is_analysed_as_far_as_it_goes(tmp_path, capsys):
    scenario_path = short_scenario(tmp_path, duration_s=0.4)
    write_bag_of_simulation(tmp_path / 'bag', scenario_path,
                            skip=('/robot_3/odom', '/robot_2/internals'))
    out = tmp_path / 'out'
    assert analyze_program.main([str(tmp_path / 'bag'), '--out', str(out), '--no-animation']) == 0
    err = capsys.readouterr().err
    assert 'missing: /robot_3/odom' in err and 'missing: /robot_2/internals' in err
    assert 'Traceback' not in err
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['robots'] == [1, 2, 4]
    assert metrics['periods'] == 21
    assert metrics['lyapunov_initial'] is None   # robot 2's internals are not there

    write_bag_of_simulation(tmp_path / 'no_reference', scenario_path, skip=('/reference',))
    assert analyze_program.main([str(tmp_path / 'no_reference'), '--out', str(out)]) == 2
    assert 'missing: /reference' in one_error_line(capsys)
