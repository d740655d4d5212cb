"""The layout rules: every package built from the workspace, dependencies one way,
every import declared in package.xml, topic names spelled only in
formation_common.names, no module over 500 lines without a reason (src/ and
benchmarks/ alike), the core of the project free of ROS, and the studies loading
neither ROS nor the runner's package."""

import ast
import importlib
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from formation_common import names

ROOT = Path(__file__).resolve().parents[1]

#: The project's packages, each importing only from itself and those to its left.
PACKAGES = ('formation_loops', 'formation_common', 'formation_safety', 'reference_generator',
            'formation_robot', 'formation_controller', 'robot_sim_node', 'formation_network',
            'formation_lab', 'formation_tools', 'formation_trials', 'formation_studies')

#: The modules that talk to ROS: node plumbing, nodes, message conversions and the tools
#: on the ROS graph. Every other module of the project is core: it imports neither
#: rclpy nor message types, directly or through one of these.
ROS_MODULES = frozenset({
    'formation_common.executor', 'formation_common.lifecycle', 'formation_common.parameters',
    'formation_common.source_guard',
    'formation_common.qos', 'formation_common.codecs',
    'formation_safety.e_stop', 'formation_safety.node', 'reference_generator.node',
    'formation_network.clock_node', 'formation_network.relay_node',
    'robot_sim_node.sim_node', 'robot_sim_node.frames',
    'formation_robot.node', 'formation_robot.loop_parameters',
    'formation_controller.node',
    'formation_controller.command_output',
    'formation_trials.analyze', 'formation_trials.container', 'formation_trials.markers',
    'formation_tools.qos_matching', 'formation_trials.recorder', 'formation_tools.replay',
    'formation_tools.lifecycle_client', 'formation_trials.lifecycle_manager',
    'formation_trials.processes', 'formation_trials.trial',
    'formation_trials.observer', 'formation_trials.stalls',
    'formation_tools.topics', 'formation_trials.programs.analyze',
    'formation_tools.programs.replay', 'formation_trials.programs.run',
    'formation_tools.programs.topics', 'formation_tools.param_client',
    'formation_tools.programs.ros2',
})

#: rosdep keys of the third-party Python modules the packages import; any other
#: import that is neither the standard library nor a project package is a ROS package
#: and its key is its name.
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'PIL': 'python3-pil',
               'pandas': 'python3-pandas', 'joblib': 'python3-joblib', 'tqdm': 'python3-tqdm'}

#: Imports without a rosdep key: a package.xml comment must name them with a pip note.
PIP_ONLY = ('rosbags', 'mcap', 'quadprog', 'ray', 'dask', 'numba', 'llvmlite')

MAX_LINES = 500
#: What the docstring of a longer module says, in the sentence that gives the reason.
LONG_MODULE_MARKER = 'over 500 lines'


def project_modules():
    """``{module name: (package, path)}`` of every .py under src/<package>/<package>/."""
    found = {}
    for package in PACKAGES:
        base = ROOT / 'src' / package
        for path in sorted((base / package).rglob('*.py')):
            parts = path.relative_to(base).with_suffix('').parts
            if parts[-1] == '__init__':
                parts = parts[:-1]
            found['.'.join(parts)] = (package, path)
    return found


MODULES = project_modules()


def imported_names(name, path):
    """Every module ``name`` (at ``path``) imports, anywhere in it (inside functions
    too), relative imports resolved; ``from a import b`` gives ``a`` and ``a.b``."""
    own_package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = own_package.split('.')[:len(own_package.split('.')) - node.level + 1]
                module = '.'.join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            found.add(module)
            found.update(f'{module}.{alias.name}' for alias in node.names)
    return found


def is_ros(root):
    """Whether the top-level module ``root`` is rclpy, rosidl or a message package."""
    return root.startswith(('rclpy', 'rosidl')) or root.endswith(('_msgs', '_srvs',
                                                                   '_interfaces'))


def imported_roots(name):
    """The top-level modules ``name`` imports, the standard library left out."""
    return {module.split('.')[0] for module in imported_names(name, MODULES[name][1])
            if module.split('.')[0] not in sys.stdlib_module_names}


@pytest.mark.parametrize('name', PACKAGES)
def test_package_built_from_the_workspace(name):
    module = importlib.import_module(name)
    assert Path(module.__file__).resolve().is_relative_to(ROOT / 'src' / name)
    marker = (ROOT / 'ros2_ws' / 'install' / name / 'share' / 'ament_index' / 'resource_index'
              / 'packages' / name)
    assert marker.exists()


@pytest.mark.parametrize('package', PACKAGES)
def test_dependencies_point_one_way(package):
    allowed = set(PACKAGES[:PACKAGES.index(package) + 1])
    wrong = {name: sorted(imported_roots(name) & (set(PACKAGES) - allowed))
             for name, (owner, _) in MODULES.items() if owner == package}
    assert not {name: roots for name, roots in wrong.items() if roots}, \
        f'{package} may import only from {sorted(allowed)}'


def package_xml(package):
    """``(run-time dependency keys, comment texts)`` of ``package``'s package.xml."""
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    tree = ET.parse(ROOT / 'src' / package / 'package.xml', parser)
    declared = {element.text.strip() for element in tree.iter()
                if element.tag in ('depend', 'exec_depend')}
    comments = [element.text for element in tree.iter() if element.tag is ET.Comment]
    return declared, comments


def needed_keys(package):
    """``{rosdep key: importing modules}`` of ``package``, the pip-only imports left out."""
    needed = {}
    for name, (owner, _) in MODULES.items():
        if owner != package:
            continue
        for root in imported_roots(name) - {package} - set(PIP_ONLY):
            needed.setdefault(ROSDEP_KEYS.get(root, root), []).append(name)
    return needed


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_declares_every_import(package):
    declared, comments = package_xml(package)
    missing = {key: users for key, users in needed_keys(package).items() if key not in declared}
    assert not missing, f'{package}/package.xml lacks these keys (imported by those modules)'
    pip_only = {root for name, (owner, _) in MODULES.items() if owner == package
                for root in imported_roots(name) & set(PIP_ONLY)}
    unnamed = [root for root in sorted(pip_only)
               if not any(root in text and 'pip' in text for text in comments)]
    assert not unnamed, f'{package}/package.xml: name these in a comment with a pip note'


@pytest.mark.parametrize('package', ('formation_tools', 'formation_trials'))
def test_the_bag_tools_declare_the_message_packages_of_every_topic(package):
    """The recorder, the replay and the analysis load the message class of each topic by
    its type name (qos_matching.message_class), an import no parse of the code sees."""
    declared, _ = package_xml(package)
    kinds = {value.type.split('/')[0] for value in vars(names).values()
             if isinstance(value, names.Topic)}
    assert kinds <= declared, f'{package}/package.xml lacks {sorted(kinds - declared)}'


#: Project packages a package runs as programs rather than imports: the studies'
#: ``--distributed`` and ``--live`` trials are ``formation_trials.programs.run``
#: processes (formation_studies.trials).
RUN_ONLY = {'formation_studies': {'formation_trials'}}


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_declares_no_project_package_it_does_not_import(package):
    declared, _ = package_xml(package)
    unused = (declared & set(PACKAGES)) - set(needed_keys(package)) - RUN_ONLY.get(package, set())
    assert not unused, f'{package}/package.xml declares project packages it does not import'


def test_the_studies_import_neither_ros_nor_the_runner():
    """Every module of formation_studies, imported in a fresh interpreter, loads no
    rclpy, no message package and no module of the runner's package."""
    modules = sorted(name for name, (owner, _) in MODULES.items()
                     if owner == 'formation_studies')
    code = ('import importlib, sys\n'
            f'for name in {modules!r}:\n'
            '    importlib.import_module(name)\n'
            'print("\\n".join(sorted(sys.modules)))')
    loaded = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=120, check=True).stdout.split()
    wrong = [name for name in loaded
             if is_ros(name.split('.')[0]) or name.split('.')[0] == 'formation_trials']
    assert not wrong, 'formation_studies loads these'


def topic_names():
    """``(absolute, robot-relative)`` topic names, from formation_common.names."""
    topics = {value.name for value in vars(names).values() if isinstance(value, names.Topic)}
    absolute = {name for name in topics if name.startswith('/')}
    return absolute, topics - absolute


def spells_a_topic(text, absolute, relative):
    """Whether ``text`` is a topic name or ends in one after a slash (``/robot_1/odom``,
    the ``/odom`` of ``f'{ns}/odom'``)."""
    return (text in absolute or (text in relative and '/' in text)
            or any(text.endswith(f'/{name}') for name in relative))


def documentation_strings(tree):
    """The ids of the string statements (docstrings and the like) of ``tree``."""
    return {id(node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)}


def topic_literals(path):
    """``[(line, text)]`` of the topic names spelled out in the code of ``path``.

    A robot-relative name without a slash (``odom``, ``internals``) is also an
    ordinary word (a dictionary key, a kind of record), so it counts only where it is
    passed to a call, the way a topic name reaches create_publisher or robot_topic.
    """
    absolute, relative = topic_names()
    tree = ast.parse(path.read_text(), str(path))
    skip = documentation_strings(tree)
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            found.update((arg.lineno, arg.value) for arg in [*node.args, *(
                keyword.value for keyword in node.keywords)]
                if isinstance(arg, ast.Constant) and arg.value in relative)
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and id(node) not in skip and spells_a_topic(node.value, absolute, relative)):
            found.add((node.lineno, node.value))
    return sorted(found)


def code_files():
    """Every .py of src/ and benchmarks/."""
    return sorted([*(ROOT / 'src').rglob('*.py'), *(ROOT / 'benchmarks').glob('*.py')])


def test_topic_names_are_spelled_only_in_the_names_module():
    names_module = Path(names.__file__).resolve()
    found = {str(path.relative_to(ROOT)): topic_literals(path) for path in code_files()
             if path.resolve() != names_module}
    assert not {path: literals for path, literals in found.items() if literals}, \
        'take these names from formation_common.names'


@pytest.mark.parametrize('path', code_files(), ids=lambda path: str(path.relative_to(ROOT)))
def test_no_module_over_500_lines_without_a_reason(path):
    lines = len(path.read_text().splitlines())
    relative = str(path.relative_to(ROOT))
    if lines <= MAX_LINES:
        return
    docstring = ast.get_docstring(ast.parse(path.read_text())) or ''
    assert LONG_MODULE_MARKER in ' '.join(docstring.split()), \
        f'{relative} has {lines} lines: split it, or say why in its docstring ' \
        f'("... {LONG_MODULE_MARKER} because ...")'


def ros_imports(name):
    """The ROS packages and ROS-facing project modules ``name`` imports."""
    modules = imported_names(name, MODULES[name][1])
    return sorted({module.split('.')[0] for module in modules if is_ros(module.split('.')[0])}
                  | (modules & ROS_MODULES) - {name})


def test_ros_modules_exist_and_talk_to_ros():
    assert ROS_MODULES <= set(MODULES), 'ROS_MODULES names modules that are not there'
    quiet = sorted(name for name in ROS_MODULES if not ros_imports(name))
    assert not quiet, 'these import nothing of ROS: take them off ROS_MODULES'


@pytest.mark.parametrize('name', sorted(set(MODULES) - ROS_MODULES))
def test_core_module_imports_neither_rclpy_nor_messages(name):
    assert not ros_imports(name), \
        f'{name} is core: move what needs ROS out, or add it to ROS_MODULES if it is a ' \
        'node, a conversion or a tool on the ROS graph'
