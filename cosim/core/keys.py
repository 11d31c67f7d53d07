"""Refusing the keys a user's file does not have, with the closest known key, and showing untrusted values.

A misspelled key is never dropped: ``"paramters"`` would leave every parameter at its default without a
word. The wording follows the campaign specs' (``<where>: <key>: unknown key (known: ...)``).
"""

from __future__ import annotations

import difflib
import json
import re
from collections.abc import Iterable, Mapping

from .errors import TailsitterError

#: A key shown as it is in a message: a plain word.
_BARE = re.compile(r"[A-Za-z_][A-Za-z0-9_-]{0,59}")


def shown(value: object, limit: int = 60) -> str:
    """``value`` for a one-line message: its JSON (or repr), control characters escaped, cut to ``limit``."""
    if isinstance(value, str):
        text = repr(value)
    else:
        try:
            text = json.dumps(value, allow_nan=True, default=repr)
        except (TypeError, ValueError, RecursionError):
            text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def named(text: object, limit: int = 60) -> str:
    """A name for a message as it is if it is short and printable, else as :func:`shown` (quoted, escaped)."""
    plain = isinstance(text, str) and text.isprintable() and text == text.strip() and 0 < len(text) <= limit
    return text if plain else shown(text, limit)  # type: ignore[return-value]


def unknown_key(key: object, known: Iterable[str]) -> str:
    """``unknown key (did you mean 'parameters'? known: components, connections, parameters)``."""
    known = tuple(known)
    near = difflib.get_close_matches(key, known, n=1) if isinstance(key, str) else []
    hint = f"did you mean {near[0]!r}? " if near else ""
    return f"unknown key ({hint}known: {', '.join(known)})"


def check_keys(
    table: Mapping[object, object], known: Iterable[str], where: str, error: type[TailsitterError] = TailsitterError
) -> None:
    """Raise ``error`` naming ``where`` and the first key of ``table`` not in ``known``, with a suggestion."""
    known = tuple(known)
    for key in table:
        if key not in known:
            name = key if isinstance(key, str) and _BARE.fullmatch(key) else shown(key)
            raise error(f"{where}: {name}: {unknown_key(key, known)}")
