"""Python-side validation raises the same :class:`vmc.InvalidInputError` as the core,
with its ``field``, ``expected``, ``got`` and ``reason`` attributes."""

from typing import Optional, Tuple, Union

from . import _vmc

Expected = Union[int, float, str, Tuple[Optional[float], Optional[float]], None]
Got = Union[int, float, str, Tuple[float, float], None]


def invalid(field: Optional[str], message: str, *, expected: Expected = None, got: Got = None,
            reason: Optional[str] = None) -> _vmc.InvalidInputError:
    """An ``InvalidInputError(message)`` about ``field``; the reason defaults to the message."""
    exc = _vmc.InvalidInputError(message)
    exc.field = field
    exc.expected = expected
    exc.got = got
    exc.reason = message if reason is None else reason
    return exc


def invalid_at(field: str, reason: str, *, expected: Expected = None, got: Got = None) -> _vmc.InvalidInputError:
    """``InvalidInputError("{field}: {reason}")``, the core's wording."""
    return invalid(field, f"{field}: {reason}", expected=expected, got=got, reason=reason)
