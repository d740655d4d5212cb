"""Bounded YAML: alias bombs, recursion and deep nesting are refused before they are
built; ordinary documents load as yaml.safe_load loads them."""

import time

import pytest
import yaml

from formation_common.bounded_yaml import YamlError, expanded_size, load_yaml_text, read_yaml_file


def alias_bomb(levels, fan_out=10):
    """A document of ``levels`` anchors, each a list of ``fan_out`` aliases of the last."""
    lines = ['a0: &a0 [' + ', '.join(['x'] * fan_out) + ']']
    for k in range(1, levels):
        lines.append(f'a{k}: &a{k} [' + ', '.join([f'*a{k - 1}'] * fan_out) + ']')
    return '\n'.join(lines) + '\n'


def test_an_alias_bomb_is_refused_quickly_and_in_one_line():
    start = time.perf_counter()
    with pytest.raises(YamlError) as info:
        load_yaml_text(alias_bomb(9), 'bomb.yaml')
    assert time.perf_counter() - start < 5.0
    message = str(info.value)
    assert message.startswith('bomb.yaml: the document expands to more than 100000 nodes')
    assert '\n' not in message


def test_a_top_level_list_of_aliases_is_refused_too():
    text = alias_bomb(8) + 'top: [' + ', '.join(['*a7'] * 10) + ']\n'
    with pytest.raises(YamlError, match='expands to more than'):
        load_yaml_text(text, 'list.yaml')


def test_a_recursive_alias_and_deep_nesting_are_refused():
    with pytest.raises(YamlError, match='expands to more than'):
        load_yaml_text('- &a [*a]\n', 'loop.yaml')
    with pytest.raises(YamlError, match='nested too deeply'):
        load_yaml_text('[' * 20_000 + ']' * 20_000, 'deep.yaml')


def test_a_document_within_the_bounds_loads_as_safe_load_does():
    text = alias_bomb(3) + 'name: swap4\nvalue: 1.5e-3\n'
    assert load_yaml_text(text, 'ok.yaml') == yaml.safe_load(text)
    assert load_yaml_text('', 'empty.yaml') is None


def test_expanded_size_counts_every_alias_as_its_subtree():
    node = yaml.compose(alias_bomb(3, fan_out=2))
    # a0: 1 list + 2 scalars = 3; a1: 1 + 2 * 3 = 7; a2: 1 + 2 * 7 = 15; the mapping
    # adds itself and its three keys.
    assert expanded_size(node, 10_000) == 1 + 3 + 3 + 7 + 15


def test_a_syntax_error_names_line_and_column(tmp_path):
    path = tmp_path / 's.yaml'
    path.write_text('a: 1\nb: [2\n', encoding='utf-8')
    with pytest.raises(YamlError) as info:
        read_yaml_file(path)
    assert str(info.value).startswith(f'{path}:3:1: not valid YAML')


def test_only_regular_files_of_bounded_size_are_read(tmp_path):
    with pytest.raises(YamlError, match='cannot read'):
        read_yaml_file(tmp_path / 'missing.yaml')
    with pytest.raises(YamlError, match='not a regular file'):
        read_yaml_file(tmp_path)
    path = tmp_path / 'big.yaml'
    path.write_text('x: 1\n' + '#' * 100 + '\n', encoding='utf-8')
    with pytest.raises(YamlError, match='more than the 50'):
        read_yaml_file(path, max_bytes=50)
    path.write_bytes(b'x: \xff\n')
    with pytest.raises(YamlError, match='not UTF-8'):
        read_yaml_file(path)
