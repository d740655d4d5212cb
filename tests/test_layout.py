"""The three ament_python packages are built by colcon and importable."""

import importlib

import pytest


@pytest.mark.parametrize('name', ['formation_controller', 'robot_sim_node', 'reference_generator'])
def test_package_importable(name):
    module = importlib.import_module(name)
    assert 'ros2_ws' in module.__file__ or 'src' in module.__file__
