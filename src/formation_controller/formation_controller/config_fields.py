"""Typed fields of a YAML configuration block, each refused with a
:class:`ScenarioError` that names where it is and what it got."""

import math
import reprlib
import numbers
from collections.abc import Mapping


class ScenarioError(ValueError):
    """A scenario that is malformed or breaks an assumption of the paper.

    The message names the offending key or the violated condition (with its
    equation number in the paper) and the robots involved.
    """


def expect_mapping(value, where):
    if not isinstance(value, Mapping):
        raise ScenarioError(f'{where}: must be a mapping, got {describe(value)}')
    return value


def check_keys(block, where, required, optional=()):
    allowed = (*required, *optional)
    unknown = [key for key in block if key not in allowed]
    if unknown:
        raise ScenarioError(f'{where}: unknown key {quote_names(unknown)} (allowed: {", ".join(allowed)})')
    missing = [key for key in required if key not in block]
    if missing:
        raise ScenarioError(f'{where}: missing key {quote_names(missing)}')


def expect_number(value, where, *, positive=False):
    # bool is an int in Python, but `yes` in YAML is never meant as 1.
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        raise ScenarioError(f'{where}: must be a number, got {describe(value)}')
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f'{where}: must be finite, got {value}')
    if positive and value <= 0.0:
        raise ScenarioError(f'{where}: must be positive, got {value:g}')
    return value


def expect_numbers(value, where, length, *, positive=False):
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f'{where}: must be a list of {length} numbers, got {describe(value)}')
    if len(value) != length:
        raise ScenarioError(f'{where}: must have {length} entries, got {len(value)}')
    return tuple(expect_number(item, f'{where}[{k}]', positive=positive) for k, item in enumerate(value))


def expect_integer(value, where):
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        raise ScenarioError(f'{where}: must be an integer, got {describe(value)}')
    return int(value)


# An error message quotes a short prefix of a value, which may be megabytes long
# (reprlib bounds the work, the cut the length).
_QUOTE = reprlib.Repr()
_QUOTE.maxstring = _QUOTE.maxother = 40
_QUOTE.maxlist = _QUOTE.maxdict = _QUOTE.maxtuple = 4
_QUOTE.maxlevel = 3
_QUOTED_CHARACTERS = 80


def describe(value):
    quoted = _QUOTE.repr(value)
    if len(quoted) > _QUOTED_CHARACTERS:
        quoted = quoted[:_QUOTED_CHARACTERS] + '...'
    text = f'{quoted} ({type(value).__name__})'
    # PyYAML follows YAML 1.1, which reads 1e-3 (no dot) as a string.
    if isinstance(value, str) and 'e' in value.lower() and any(c.isdigit() for c in value):
        try:
            float(value)
        except ValueError:
            return text
        return f'{text}; YAML 1.1 reads an exponent without a dot as text, write e.g. 1.0e-3'
    return text


def quote_names(keys):
    return ', '.join(repr(key) for key in keys)
