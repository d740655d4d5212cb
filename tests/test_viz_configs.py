"""The RViz 2 config and the Foxglove layout of formation_lab (docs/visualization.md):
both load, look at the world frame ``map`` from above, name only topics the project
publishes (formation_common.names), each with the display its type calls for, and
cover robots 1 to 5."""

import json
import math
import re
from pathlib import Path

import yaml

from formation_common import names

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'src' / 'formation_lab' / 'config'
RVIZ = CONFIG / 'formation.rviz'
FOXGLOVE = CONFIG / 'foxglove_layout.json'
ROBOTS = range(1, 6)

#: The transform topics: /tf is in names.py; /tf_static may not be (yet).
TF_TOPICS = {'/tf', '/tf_static'}


def published_topics():
    """Every topic name the configs may use, by type: the trial's own, and each of
    robots 1-5's (their namespaces by the default format, /robot_<id>)."""
    topics = {name: 'tf2_msgs/msg/TFMessage' for name in TF_TOPICS}
    for topic in (names.TF, names.TRIAL_MARKERS, names.MONITOR_STATE):
        topics[topic.name] = topic.type
    for robot in ROBOTS:
        for topic in (names.ROBOT_DESCRIPTION, names.ODOM, names.INTERNALS):
            topics[names.robot_topic(robot, topic)] = topic.type
    return topics


def walk(node):
    """Every mapping in ``node`` (mappings and lists, nested)."""
    if isinstance(node, dict):
        yield node
        for value in node.values():
            yield from walk(value)
    elif isinstance(node, list):
        for value in node:
            yield from walk(value)


def strings(node):
    """Every string in ``node``, mapping keys included."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from strings(key)
            yield from strings(value)
    elif isinstance(node, list):
        for value in node:
            yield from strings(value)
    elif isinstance(node, str):
        yield node


def rviz():
    return yaml.safe_load(RVIZ.read_text(encoding='utf-8'))


def foxglove():
    return json.loads(FOXGLOVE.read_text(encoding='utf-8'))


def rviz_displays(config):
    """Every display of the config, those inside groups included."""
    def displays(items):
        for item in items:
            yield item
            yield from displays(item.get('Displays', []))
    return list(displays(config['Visualization Manager']['Displays']))


def rviz_topic(display):
    """The topic a display subscribes to, or None (Grid, TF: tf2 listens itself)."""
    for key in ('Topic', 'Description Topic'):
        if isinstance(display.get(key), dict):
            return display[key]['Value']
    return None


# --- RViz 2 ----------------------------------------------------------------------------

def test_rviz_config_is_what_rviz2_saves():
    config = rviz()
    assert set(config) == {'Panels', 'Visualization Manager', 'Window Geometry'}
    assert all(panel['Class'].startswith('rviz_common/') for panel in config['Panels'])
    manager = config['Visualization Manager']
    for display in rviz_displays(config):
        assert re.fullmatch(r'rviz_(default_plugins|common)/\w+', display['Class']), display
        assert display['Enabled'] is True and display['Value'] is True, display['Name']
    assert manager['Global Options']['Fixed Frame'] == names.WORLD_FRAME == 'map'
    # Only tools that publish nothing (no goal, pose estimate or clicked point).
    assert all('Topic' not in tool for tool in manager['Tools'])


def test_rviz_looks_down_on_20_m_around_the_origin():
    manager = rviz()['Visualization Manager']
    view = manager['Views']['Current']
    assert view['Class'] == 'rviz_default_plugins/TopDownOrtho'
    assert (view['X'], view['Y'], view['Angle']) == (0, 0, 0)
    assert view['Target Frame'] == '<Fixed Frame>'
    # Scale is pixels per metre: the 3D view of the saved window is about 800 px high.
    assert 16 <= 800 / view['Scale'] <= 25
    grid, = [d for d in manager['Displays'] if d['Class'] == 'rviz_default_plugins/Grid']
    assert grid['Plane Cell Count'] * grid['Cell Size'] == 20
    assert grid['Reference Frame'] == '<Fixed Frame>'


def test_rviz_names_only_published_topics_each_with_its_display():
    config = rviz()
    topics = published_topics()
    display_type = {'rviz_default_plugins/RobotModel': 'std_msgs/msg/String',
                    'rviz_default_plugins/Odometry': 'nav_msgs/msg/Odometry',
                    'rviz_default_plugins/MarkerArray': 'visualization_msgs/msg/MarkerArray'}
    named = set()
    for display in rviz_displays(config):
        topic = rviz_topic(display)
        if topic is None:
            continue
        assert topic in topics, f'{display["Name"]}: {topic} is not a topic the project publishes'
        assert display_type[display['Class']] == topics[topic], (display['Class'], topic)
        named.add(topic)
    # Nothing else in the displays looks like a topic name.
    assert {s for s in strings(config['Visualization Manager']) if s.startswith('/')} == named
    assert names.TRIAL_MARKERS.name in named
    classes = {d['Class'] for d in rviz_displays(config)}
    assert 'rviz_default_plugins/TF' in classes


def test_rviz_shows_robots_1_to_5():
    displays = rviz_displays(rviz())
    models = {d['TF Prefix']: d for d in displays
              if d['Class'] == 'rviz_default_plugins/RobotModel'}
    odometry = {rviz_topic(d): d for d in displays
                if d['Class'] == 'rviz_default_plugins/Odometry'}
    assert set(models) == {f'robot_{i}' for i in ROBOTS}
    for robot in ROBOTS:
        model = models[f'robot_{robot}']
        assert model['Description Source'] == 'Topic'
        topic = model['Description Topic']
        assert topic['Value'] == names.robot_topic(robot, names.ROBOT_DESCRIPTION)
        # The description is latched: a transient-local reader gets it after the fact.
        assert topic['Durability Policy'] == 'Transient Local'
        odom = odometry[names.robot_topic(robot, names.ODOM)]
        assert odom['Keep'] == 1 and odom['Shape']['Value'] == 'Arrow'
        # Best effort matches every odometry publisher, reliable or not.
        assert odom['Topic']['Reliability Policy'] == 'Best Effort'
    assert len(odometry) == len(ROBOTS)


# --- Foxglove --------------------------------------------------------------------------

def panels(layout, kind):
    return {panel_id: config for panel_id, config in layout['configById'].items()
            if panel_id.split('!')[0] == kind}


def test_foxglove_layout_has_its_parts():
    layout = foxglove()
    assert set(layout) >= {'configById', 'globalVariables', 'userNodes', 'playbackConfig',
                           'layout'}

    def leaves(node):
        if isinstance(node, str):
            return {node}
        return leaves(node['first']) | leaves(node['second'])

    assert leaves(layout['layout']) == set(layout['configById'])
    assert all(re.fullmatch(r'\w+![\w-]+', panel_id) for panel_id in layout['configById'])
    three_d, = panels(layout, '3D').values()
    assert three_d['followTf'] == names.WORLD_FRAME == 'map'
    assert three_d['followMode'] == 'follow-pose'
    camera = three_d['cameraState']
    assert camera['perspective'] is False and camera['target'] == [0, 0, 0]
    assert camera['phi'] == 0
    # An orthographic camera shows 2 distance tan(fovy / 2) across: about 20 m.
    across = 2 * camera['distance'] * math.tan(math.radians(camera['fovy']) / 2)
    assert 18 <= across <= 25
    grids = [layer for layer in three_d['layers'].values() if layer['layerId'] == 'foxglove.Grid']
    assert [(g['frameId'], g['size']) for g in grids] == [('map', 20)]


def test_foxglove_names_only_published_topics():
    layout = foxglove()
    topics = published_topics()
    named = {s.split('.')[0] for s in strings(layout) if s.startswith('/')}
    assert named <= set(topics), named - set(topics)
    three_d, = panels(layout, '3D').values()
    assert TF_TOPICS | {names.TRIAL_MARKERS.name} <= set(three_d['topics'])
    for topic in three_d['topics']:
        assert topics[topic] in ('tf2_msgs/msg/TFMessage', 'visualization_msgs/msg/MarkerArray',
                                 'nav_msgs/msg/Odometry'), topic
    for layer in three_d['layers'].values():
        if layer['layerId'] == 'foxglove.Urdf':
            assert topics[layer['topic']] == 'std_msgs/msg/String'


def test_foxglove_plots_the_lyapunov_share_and_shows_the_monitor():
    layout = foxglove()
    plot, = panels(layout, 'Plot').values()
    paths = [path['value'] for path in plot['paths']]
    assert paths == [names.robot_topic(1, names.INTERNALS) + '.lyapunov_share']
    # The field is one of the controller's internals message.
    package, _, message = names.INTERNALS.type.partition('/msg/')
    assert (package, message) == ('formation_interfaces', 'ControllerInternals')
    definition = (ROOT / 'src' / 'formation_interfaces' / 'msg' / f'{message}.msg').read_text()
    assert re.search(r'^float64 lyapunov_share$', definition, re.MULTILINE)
    raw, = panels(layout, 'RawMessages').values()
    assert raw['topicPath'] == names.MONITOR_STATE.name == '/collision_monitor/state'


def test_foxglove_shows_robots_1_to_5():
    three_d, = panels(foxglove(), '3D').values()
    urdfs = {layer['framePrefix']: layer for layer in three_d['layers'].values()
             if layer['layerId'] == 'foxglove.Urdf'}
    # Foxglove prepends the prefix as it is; RViz adds the '/' itself.
    assert set(urdfs) == {f'robot_{i}/' for i in ROBOTS}
    for robot in ROBOTS:
        layer = urdfs[f'robot_{robot}/']
        assert layer['sourceType'] == 'topic' and layer['visible'] is True
        assert layer['topic'] == names.robot_topic(robot, names.ROBOT_DESCRIPTION)
        odom = three_d['topics'][names.robot_topic(robot, names.ODOM)]
        assert odom['visible'] is True and odom['type'] == 'arrow'
