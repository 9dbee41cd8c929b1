"""One registry per family of tracking strategies (4.3.1, 4.3.2, Algorithm 1).

A strategy is a small class with a ``name``, a pydantic ``Settings`` model
(its own documented parameters; ``method`` is the registry name) and a
constructor taking those settings. The config's accepted names and the shape
of ``feature_types.<type>.position`` / ``probability`` / ``assignment`` come
from here, so a new variant is one registered class.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Generic, TypeVar, Union

from pydantic import BaseModel, ConfigDict, Field


class ComponentSettings(BaseModel):
    """Base of every strategy's settings: frozen, no unknown keys, no inf/nan.

    Numbers are strict (``true`` where a number goes is an error, not 1.0).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    method: str


class Component:
    """Base of a strategy: ``name`` and ``Settings`` are set by each subclass."""

    name: ClassVar[str]
    Settings: ClassVar[type[ComponentSettings]]

    def __init__(self, settings: ComponentSettings) -> None:
        self.settings = settings


C = TypeVar("C", bound=Component)


class Registry(Generic[C]):
    """The strategies of one family, by name.

    Args:
        kind: what they choose, for messages (``"position"``).
        default: the name used when the config gives none.
    """

    def __init__(self, kind: str, default: str) -> None:
        self.kind = kind
        self.default = default
        self._classes: dict[str, type[C]] = {}

    def register(self, cls: type[C]) -> type[C]:
        """Class decorator: add ``cls`` under ``cls.name``."""
        self._classes[cls.name] = cls
        return cls

    def names(self) -> tuple[str, ...]:
        return tuple(self._classes)

    def __contains__(self, name: object) -> bool:
        return name in self._classes

    def settings_type(self) -> Any:
        """The config field's type: the settings models, told apart by ``method``."""
        models = tuple(cls.Settings for cls in self._classes.values())
        if len(models) == 1:
            return models[0]
        return Annotated[Union[models], Field(discriminator="method")]  # noqa: UP007

    def default_settings(self) -> ComponentSettings:
        return self._classes[self.default].Settings(method=self.default)

    def normalise(self, value: Any, key: str) -> Any:
        """The config value as a mapping with a known ``method`` (before validation).

        A bare name is short for ``{method: name}``; a mapping without
        ``method`` means the default.

        Raises:
            ValueError: the method is not a name of this registry (the message
                names ``key``, the value and the accepted names).
        """
        shown_key = key if isinstance(value, str) else f"{key}.method"
        if isinstance(value, str):
            value = {"method": value}
        if not isinstance(value, Mapping):
            return value  # pydantic words the type error
        value = dict(value)
        method = value.setdefault("method", self.default)
        if method not in self._classes:
            raise ValueError(
                f"{shown_key} = {json.dumps(method, default=str)}: unknown {self.kind} "
                f"method; accepted: {', '.join(self._classes)}"
            )
        return value

    def build(self, settings: ComponentSettings) -> C:
        """The strategy of these settings."""
        return self._classes[settings.method](settings)
