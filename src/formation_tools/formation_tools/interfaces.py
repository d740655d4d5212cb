"""``ros2 interface show`` for the venv: a message's or service's definition, with
every nested type expanded below its field, one tab deeper, as the real verb prints
it (the top level with its comments, nested types without theirs).

Definitions are read from each package's ``share/<pkg>/msg|srv`` through the ament
index (:func:`definition_path`), the installed ``.msg`` and ``.srv`` files that the
real CLI reads too; the bag tools take the schemas they write from there as well.
"""

import re
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})
_ARRAY = re.compile(r'\[[^\]]*\]$')
_BOUND = re.compile(r'<=\d+$')


class InterfaceError(LookupError):
    """A type name that names no installed interface."""


def definition_path(type_name):
    """The installed ``.msg`` or ``.srv`` file of ``type_name`` (``pkg/msg/Name``).

    Raises
    ------
    InterfaceError
        For a malformed name, an unknown package or a type it does not have.
    """
    parts = type_name.split('/')
    if len(parts) != 3 or parts[1] not in ('msg', 'srv'):
        raise InterfaceError(f'{type_name!r} is not of the form pkg/msg/Name or pkg/srv/Name')
    package, kind, name = parts
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise InterfaceError(f'unknown package {package!r}') from None
    path = share / kind / f'{name}.{kind}'
    if not path.is_file():
        raise InterfaceError(f'{package} has no {kind} {name!r}')
    return path


def _field_type(line, package):
    """The full message type of a field line (``pkg/msg/Name``), or None for a
    primitive, a constant, a comment or the ``---`` of a service."""
    code = line.split('#', 1)[0].strip()
    words = code.split()
    # A constant (NAME=value) is no field.
    if len(words) < 2 or '=' in code:
        return None
    kind = _BOUND.sub('', _ARRAY.sub('', words[0]))
    if kind in PRIMITIVES or kind.startswith(('string<', 'wstring<')):
        return None
    if '/' in kind:
        pkg, name = kind.split('/')[0], kind.split('/')[-1]
        return f'{pkg}/msg/{name}'
    return f'{package}/msg/{kind}'


def _nested(type_name, depth):
    """The lines of ``type_name`` without comments or blank lines, ``depth`` tabs in,
    each nested type expanded below its field."""
    package = type_name.split('/')[0]
    out = []
    for line in definition_path(type_name).read_text(encoding='utf-8').splitlines():
        code = line.split('#', 1)[0].rstrip()
        if not code.strip():
            continue
        out.append('\t' * depth + code.strip())
        inner = _field_type(code, package)
        if inner is not None:
            out += _nested(inner, depth + 1)
    return out


def show(type_name):
    """The text ``ros2 interface show TYPE`` prints for ``type_name``.

    Raises
    ------
    InterfaceError
        For a malformed name, an unknown package or a type it does not have.
    """
    package = type_name.split('/')[0]
    out = []
    for line in definition_path(type_name).read_text(encoding='utf-8').splitlines():
        out.append(line.rstrip())
        inner = _field_type(line, package)
        if inner is not None:
            out += _nested(inner, 1)
    return '\n'.join(out)
