"""Strict value types of the config and the scenarios (booleans are not numbers).

pydantic's lax mode reads ``true`` as 1.0, ``0.0`` as ``false`` and ``"1"``
as 1.0; a config or scenario file that says so is a mistake, never a number.
These types accept only what they say: a :data:`Number` is an int or a float
(never a bool or a string), an :data:`Integer` an int, a :data:`Flag` a bool.
YAML lists stay accepted for tuples (pydantic's strict mode would refuse
them), since only the scalar types are strict.
"""

from __future__ import annotations

import re
from typing import Annotated

import yaml
from pydantic import BaseModel, ConfigDict, Field, Strict

__all__ = [
    "MAX_WEIGHT", "MIN_WEIGHT", "Channel", "Color", "Flag", "Integer", "Number",
    "NumberLoader", "SettingsModel", "Text", "Weight", "load_yaml",
]

#: A real number: int or float, finite (the models forbid inf/nan), never a bool or string.
Number = Annotated[float, Strict()]
#: A whole number: an int, never a bool, float or string.
Integer = Annotated[int, Strict()]
#: true or false, never 0/1 or a string.
Flag = Annotated[bool, Strict()]
#: A string, never a number.
Text = Annotated[str, Strict()]

#: Bounds of weights, scores and penalties: with these no sum, product or ratio
#: of eq. 4.22-4.30 can overflow, so scores are always finite (strict JSON).
MAX_WEIGHT = 1.0e6
MIN_WEIGHT = 1.0e-6

#: A colour channel in [0, 1].
Channel = Annotated[float, Strict(), Field(ge=0.0, le=1.0)]
#: A Table 4.1 weight.
Weight = Annotated[float, Strict(), Field(ge=-MAX_WEIGHT, le=MAX_WEIGHT)]
#: An RGB colour, each channel in [0, 1].
Color = tuple[Channel, Channel, Channel]


class SettingsModel(BaseModel):
    """Base of every config section: frozen, no unknown keys, no inf/nan."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


# ---------------------------------------------------------------------------- YAML numbers

#: YAML 1.2's floats that YAML 1.1 (PyYAML) reads as strings: ``1e-3``, ``2E5``
#: (no dot). With strict numbers they must load as numbers, as a reader expects.
_YAML12_FLOAT = re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$")


class NumberLoader(yaml.SafeLoader):
    """PyYAML's safe loader that reads ``1e-3`` (YAML 1.2) as a number, not a string.

    A quoted ``"1e-3"`` stays a string (quoted scalars are never resolved).
    """


NumberLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", _YAML12_FLOAT, list("-+0123456789.")
)


def load_yaml(text: str) -> object:
    """``yaml.safe_load`` with :class:`NumberLoader` (``1e-3`` is a number)."""
    return yaml.load(text, Loader=NumberLoader)  # noqa: S506 - a SafeLoader subclass
