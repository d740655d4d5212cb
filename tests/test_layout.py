"""The packages are built by colcon, and the math core stays free of ROS."""

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE_MODULES = [
    'reference_generator.trajectories', 'robot_sim_node.physics', 'formation_controller.bump',
    'formation_controller.law', 'formation_controller.pairs', 'formation_controller.scenario',
    'formation_controller.simulation', 'formation_controller.trace', 'formation_trials.metrics',
    'formation_trials.outputs', 'formation_trials.plots', 'robot_sim_node.radio',
    'robot_sim_node.frames', 'formation_trials.periods', 'formation_trials.trial_figures',
    'formation_trials.bag', 'formation_common.robot_loop', 'formation_controller.torque_law',
    'formation_controller.robot_loop', 'formation_controller.prediction',
    'formation_controller.realization', 'formation_controller.neighbours',
]


@pytest.mark.parametrize('name', ['formation_common', 'reference_generator', 'robot_sim_node', 'formation_controller', 'formation_trials'])
def test_package_built_from_the_workspace(name):
    module = importlib.import_module(name)
    assert Path(module.__file__).resolve().is_relative_to(ROOT / 'src' / name)
    marker = ROOT / 'ros2_ws' / 'install' / name / 'share' / 'ament_index' / 'resource_index' / 'packages' / name
    assert marker.exists()


@pytest.mark.parametrize('name', CORE_MODULES)
def test_core_module_imports_neither_rclpy_nor_messages(name):
    tree = ast.parse(Path(importlib.import_module(name).__file__).read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module)
    roots = {module.split('.')[0] for module in imported}
    assert not {root for root in roots if root.startswith(('rclpy', 'rosidl')) or root.endswith('_msgs')}
