"""Track and object ids: ``TYPE/NUMBER`` as a value, parsed once.

A track's id is its feature type and its number in that type's tracker
(``face/3``, 4.3); an object's id is ``object/NUMBER`` (DESIGN.md). The JSON
files and messages keep the string form; code that needs the parts parses it
with :meth:`TrackId.parse` (a malformed id is a :class:`IdError` that names
the id and the accepted form) instead of splitting strings.
"""

from __future__ import annotations

import functools
import re
from typing import NamedTuple

from .errors import MessageError

__all__ = ["OBJECT", "IdError", "ObjectId", "TrackId", "id_type", "id_number"]

#: The type part of an object's id.
OBJECT = "object"

_ID = re.compile(r"^([a-z][a-z0-9_]*)/([1-9][0-9]{0,17}|0)$")


class IdError(MessageError):
    """A string that is not a ``TYPE/NUMBER`` id; the message names it and the form."""


class TrackId(NamedTuple):
    """``TYPE/NUMBER``: a feature type (lower-case snake case) and a number (>= 0).

    ``str(TrackId("face", 3)) == "face/3"``; ``TrackId.parse("face/3")`` is
    its inverse. Ordering is by type, then number (not as strings: face/10
    after face/9).
    """

    type: str
    number: int

    def __str__(self) -> str:
        return f"{self.type}/{self.number}"

    @classmethod
    def parse(cls, text: object, what: str = "track id") -> TrackId:
        """The id of ``text`` (``"face/3"``).

        Raises:
            IdError: ``text`` is not a string ``TYPE/NUMBER`` (the message says
                ``what`` it should have been).
        """
        if isinstance(text, str):
            found = _parse(text)
            if found is not None:
                return cls(*found) if cls is not TrackId else found
        shown = repr(text) if len(repr(text)) <= 60 else repr(text)[:57] + "..."
        raise IdError(
            f"{what} {shown}: not TYPE/NUMBER (a lower-case type name, '/', a whole "
            "number without leading zeros, e.g. face/3)"
        )

    @classmethod
    def try_parse(cls, text: object) -> TrackId | None:
        """The id of ``text``, or None when it is not ``TYPE/NUMBER``."""
        try:
            return cls.parse(text)
        except IdError:
            return None


@functools.lru_cache(maxsize=1 << 16)
def _parse(text: str) -> TrackId | None:
    """``TYPE/NUMBER`` of ``text`` or None (ids repeat: each fusion cycle parses the same)."""
    m = _ID.match(text)
    return None if m is None else TrackId(m.group(1), int(m.group(2)))


class ObjectId(TrackId):
    """``object/NUMBER``: a fused object's id."""

    @classmethod
    def of(cls, number: int) -> ObjectId:
        """``object/<number>``."""
        return cls(OBJECT, number)

    @classmethod
    def parse(cls, text: object, what: str = "object id") -> ObjectId:
        """The id of ``text`` (``"object/2"``).

        Raises:
            IdError: not ``object/NUMBER``.
        """
        parsed = TrackId.parse(text, what)
        if parsed.type != OBJECT:
            raise IdError(f"{what} {text!r}: not object/NUMBER")
        return cls(*parsed)


def id_type(text: str) -> str | None:
    """The type part of a ``TYPE/NUMBER`` id (``face`` of ``face/3``); None for another string.

    For filtering an object's tracks, which in a team's world model also hold
    other robots' ids (``a/face/1``, :mod:`victimfusion.bus.team`): those are
    of no type of this world.
    """
    found = TrackId.try_parse(text)
    return None if found is None else found.type


def id_number(text: str) -> int:
    """The number part of a ``TYPE/NUMBER`` id (3 of ``face/3``).

    Raises:
        IdError: not ``TYPE/NUMBER``.
    """
    return TrackId.parse(text).number
