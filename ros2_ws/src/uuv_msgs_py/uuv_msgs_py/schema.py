"""
The validation every schema of the contract shares: one error type, one line per refusal.

The mission (mission.py) and its communication section (comms.py) check their values with
these; a refusal names the field by its path in the document (``vehicles[1].eta0[0]``:
mapping keys joined by dots, list indices in brackets), the value and what is allowed.
"""

from __future__ import annotations

import math
import re
import reprlib
from typing import Any, Mapping

__all__ = ['MissionError', 'number', 'check_keys', 'shown', 'key_path', 'MAX_SHOWN', 'MAX_SEED']

MAX_SHOWN = 60
"""Longest rendering of a value in a message (characters): a refusal stays one short line."""

MAX_SEED = 2 ** 53
"""Largest seed (link, noise, channel): every integer up to 2**53 is exact as a float, so a
seed survives the numeric validation and the JSON the nodes read unchanged."""

_PLAIN_KEY = re.compile(r'[A-Za-z_][A-Za-z0-9_]*|[0-9]+')

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 4, 4, 4
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 40, 40, 40
"""Bounded repr: a value shared many times over by YAML aliases is not walked whole."""


class MissionError(ValueError):
    """The mission is malformed: the message names the field, the value and what is allowed."""


def shown(value: Any) -> str:
    """Return ``repr(value)`` on one line, at most :data:`MAX_SHOWN` characters."""
    try:
        text = _REPR.repr(value)
    except (RecursionError, ValueError):  # too deep; an int beyond str()'s 4300 digits
        text = f'<{type(value).__name__}>'
    if len(text) > MAX_SHOWN:
        text = text[:MAX_SHOWN - 3] + '...'
    return text


def key_path(where: str, key: Any) -> str:
    """Return the path of mapping ``key`` below ``where`` (a plain key as is, others quoted)."""
    name = key if isinstance(key, str) and _PLAIN_KEY.fullmatch(key) else shown(key)
    return f'{where}.{name}' if where else name


def number(value: Any, where: str, ok, allowed: str) -> float:
    """Return the value as a float if it is finite, numeric, not a bool, and passes ``ok``."""
    try:
        good = (
            not isinstance(value, bool)
            and isinstance(value, (int, float))
            and math.isfinite(value)
            and ok(value)
        )
    except OverflowError:  # an int beyond the float range
        good = False
    if not good:
        raise MissionError(f'{where} = {shown(value)}: allowed {allowed}')
    return float(value)


def check_keys(data: Mapping[str, Any], allowed: set[str], where: str) -> None:
    """Refuse a non-mapping or a key outside ``allowed`` (one line naming it, what is allowed)."""
    if not isinstance(data, Mapping):
        raise MissionError(f'{where or "the scenario"} = {shown(data)}: allowed a mapping')
    for k in data:
        if not isinstance(k, str) or k not in allowed:
            raise MissionError(
                f'{key_path(where, k)}: unknown key; allowed {", ".join(sorted(allowed))}')
