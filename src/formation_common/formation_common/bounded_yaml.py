"""YAML documents read with bounds: a regular file of bounded size, and a bounded
expansion of aliases.

PyYAML's safe loader refuses arbitrary objects but not a document whose aliases
multiply (``a: &a [x, x, ...]``, ``b: &b [*a, *a, ...]``, ...): a few hundred bytes
that stand for billions of nodes. The loader builds such a document cheaply, as
shared references, and whatever then walks it (a deep copy, an error message quoting
a value, a print) runs out of memory. So the composed node graph is measured first,
counting every alias as the whole subtree it stands for, and a document beyond
:data:`MAX_NODES` is refused before anything is built from it. A FIFO or a device
given as a file would block the reader or never end: only regular files are read.

This module imports neither rclpy nor message types.
"""

import os
import stat

import yaml

#: The largest file read [bytes]; the project's largest scenario is about 5 kB.
MAX_BYTES = 1 << 20
#: The largest document, in YAML nodes with every alias expanded.
MAX_NODES = 100_000


class YamlError(ValueError):
    """A YAML source that cannot be read within the bounds, or is not YAML; the
    message is one line that starts with the source (and the line and column of a
    syntax error)."""


def read_yaml_file(path, max_bytes=MAX_BYTES, max_nodes=MAX_NODES):
    """The document in the regular file ``path``, read within the bounds.

    Raises
    ------
    YamlError
        If ``path`` is missing, not a regular file, larger than ``max_bytes``, not
        UTF-8, not YAML, or expands to more than ``max_nodes`` nodes.
    """
    try:
        info = os.stat(path)
    except OSError as err:
        raise YamlError(f'{path}: cannot read: {err.strerror}') from None
    if not stat.S_ISREG(info.st_mode):
        raise YamlError(f'{path}: not a regular file')
    if info.st_size > max_bytes:
        raise YamlError(f'{path}: {info.st_size} bytes, more than the {max_bytes} read')
    try:
        with open(path, 'rb') as stream:
            raw = stream.read(max_bytes + 1)
        text = raw.decode('utf-8')
    except OSError as err:
        raise YamlError(f'{path}: cannot read: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise YamlError(f'{path}: not UTF-8 text (byte {err.start})') from None
    if len(raw) > max_bytes:
        raise YamlError(f'{path}: more than the {max_bytes} bytes read')
    return load_yaml_text(text, str(path), max_nodes)


def load_yaml_text(text, source, max_nodes=MAX_NODES):
    """The document in ``text``, refused if it expands to more than ``max_nodes``.

    Raises
    ------
    YamlError
        If ``text`` is not one YAML document within the bound.
    """
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = expanded_size(node, max_nodes)
        if size > max_nodes:
            raise YamlError(f'{source}: the document expands to more than {max_nodes} nodes '
                            '(aliases included); refused before it is built')
        return loader.construct_document(node)
    except yaml.MarkedYAMLError as err:
        raise YamlError(f'{source}:{_where(err)} not valid YAML: {err.problem or err.context}') from None
    except yaml.YAMLError as err:
        raise YamlError(f'{source}: not valid YAML: {_one_line(str(err))}') from None
    except RecursionError:
        raise YamlError(f'{source}: nested too deeply') from None
    finally:
        loader.dispose()


def expanded_size(node, limit):
    """The number of nodes under ``node`` with every alias expanded, counted up to a
    little past ``limit`` (the count stops growing once it is known to be too big)."""
    sizes = {}

    def size(n):
        key = id(n)
        if key in sizes:
            return sizes[key]
        # A node seen again before its size is known is its own ancestor (a
        # recursive alias): count it as too big.
        sizes[key] = limit + 1
        total = 1
        if isinstance(n, yaml.SequenceNode):
            children = n.value
        elif isinstance(n, yaml.MappingNode):
            children = [part for pair in n.value for part in pair]
        else:
            children = ()
        for child in children:
            total += size(child)
            if total > limit:
                break
        sizes[key] = total
        return total

    return size(node)


def _where(err):
    mark = err.problem_mark or err.context_mark
    return f'{mark.line + 1}:{mark.column + 1}:' if mark is not None else ''


def _one_line(text):
    return ' '.join(text.split())
