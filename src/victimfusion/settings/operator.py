"""The settings of the operator's decisions (``operator``, 4.6)."""

from __future__ import annotations

from pydantic import Field

from ..messages import TYPE_NAME_PATTERN
from .types import SettingsModel

__all__ = ["OperatorConfig"]


class OperatorConfig(SettingsModel):
    """The operator's two decisions (4.6): the verification type that confirms a victim
    and the one that rejects an object; every door (console, export, learn) takes them
    from here."""

    confirm: str = Field(
        default="verified_victim", pattern=TYPE_NAME_PATTERN,
        description="The verification type (a feature type with verification: true) an "
        "operator's \"victim here\" adds.",
    )
    reject: str = Field(
        default="false_victim", pattern=TYPE_NAME_PATTERN,
        description="The verification type an operator's \"not a victim\" adds.",
    )
