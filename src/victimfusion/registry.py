"""The one registry of strategies: every family of interchangeable components, by name.

A family (tracking position, probability and assignment, 4.3.1, 4.3.2,
Algorithm 1; the object's position and probability, 4.4.1, 4.4.2; the cost of
fusion, eq. 4.21; classification, 4.5; the detectors, 4.2) is one
:class:`Registry`. A variant is one class registered in it under a name,
carrying its own parameters as a pydantic settings model whose fields have
``Field(description=...)``. The config's accepted names, and the shape of the
config key that chooses the variant (``{method: NAME, ...its parameters}``),
come from the registry, so a new variant is one class: nothing else changes.

The families, where they live and their config keys:

============================  ============================  ===============================
registry                      module                        config key
============================  ============================  ===============================
``POSITION``                  ``tracking/position.py``      ``feature_types.*.position``
``PROBABILITY``               ``tracking/probability.py``   ``feature_types.*.probability``
``ASSIGNMENT``                ``tracking/assignment.py``    ``feature_types.*.assignment``
``OBJECT_POSITION``           ``fusion/objects.py``         ``fusion.position_method``
``OBJECT_PROBABILITY``        ``fusion/objects.py``         ``fusion.probability_method``
``FUSION_COST``               ``fusion/cost.py``            ``fusion.cost``
``CLASSIFY``                  ``classify.py``               ``classify.method``
``DETECTORS``                 ``detectors/base.py``         ``detectors.*.type``
============================  ============================  ===============================

``docs/concepts/components.md`` shows how to add one. This module imports
only pydantic, so any settings model can use it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Generic, Literal, TypeVar, Union

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Component", "ComponentSettings", "Registry"]


class ComponentSettings(BaseModel):
    """Base of every strategy's settings: frozen, no unknown keys, no inf/nan.

    ``method`` is the strategy's registry name. Subclasses declare their
    parameters with the strict types of :mod:`victimfusion.settings.types`
    (``true`` where a number goes is an error, not 1.0) and a
    ``Field(description=...)`` each.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    method: str = Field(description="The strategy's name in its registry.")


class Component:
    """Base of a strategy: ``name`` and ``Settings`` are set by each subclass."""

    name: ClassVar[str]
    Settings: ClassVar[type[ComponentSettings]]

    def __init__(self, settings: ComponentSettings) -> None:
        self.settings = settings


C = TypeVar("C")


class Registry(Generic[C]):
    """The strategies of one family, by name.

    Args:
        kind: what they choose, for messages (``"position"``).
        default: the name used when the config gives none (None: a name is required).
        name_attr: the class attribute holding a class's name (``name``; the
            detectors use ``type_name``).
        settings_attr: the class attribute holding its settings model
            (``Settings``; the detectors use ``settings_model``).
    """

    def __init__(
        self,
        kind: str,
        default: str | None = None,
        *,
        name_attr: str = "name",
        settings_attr: str = "Settings",
    ) -> None:
        self.kind = kind
        self.default = default
        self._name_attr = name_attr
        self._settings_attr = settings_attr
        self._classes: dict[str, type[C]] = {}

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._classes)})"

    def register(self, cls: type[C]) -> type[C]:
        """Class decorator: add ``cls`` under its name.

        Raises:
            ValueError: another class has that name already.
        """
        name = getattr(cls, self._name_attr)
        known = self._classes.get(name)
        if known is not None and known is not cls:
            raise ValueError(f"{self.kind} {name!r} is registered already ({known})")
        self._classes[name] = cls
        return cls

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self._classes)

    def classes(self) -> dict[str, type[C]]:
        """The registered classes by name (a copy)."""
        return dict(self._classes)

    def __contains__(self, name: object) -> bool:
        return name in self._classes

    def __getitem__(self, name: str) -> type[C]:
        """The class registered as ``name``.

        Raises:
            KeyError: naming the known names.
        """
        try:
            return self._classes[name]
        except (KeyError, TypeError):
            raise KeyError(
                f"unknown {self.kind} {name!r}; known: {', '.join(sorted(self._classes))}"
            ) from None

    def settings_model(self, name: str) -> type[BaseModel]:
        """The settings model of the class registered as ``name``."""
        return getattr(self[name], self._settings_attr)

    def literal(self) -> Any:
        """``Literal[name, ...]``: the type of a config key that is a bare name."""
        return Literal[self.names()]  # type: ignore[valid-type]

    def settings_type(self) -> Any:
        """The config field's type: the settings models, told apart by ``method``."""
        models = tuple(getattr(c, self._settings_attr) for c in self._classes.values())
        if len(models) == 1:
            return models[0]
        return Annotated[Union[models], Field(discriminator="method")]  # noqa: UP007

    def default_settings(self) -> Any:
        """The settings of the default strategy, each parameter at its default."""
        if self.default is None:
            raise ValueError(f"the {self.kind} registry has no default")
        return self.settings_model(self.default)(method=self.default)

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
        if self.default is not None:
            value.setdefault("method", self.default)
        method = value.get("method")
        if not isinstance(method, str) or method not in self._classes:
            raise ValueError(
                f"{shown_key} = {json.dumps(method, default=str)}: unknown {self.kind} "
                f"method; accepted: {', '.join(self._classes)}"
            )
        return value

    def build(self, settings: Any) -> C:
        """The strategy of these settings (``settings.method`` names its class)."""
        return self._classes[settings.method](settings)

    def create(self, name: str, *args: Any, **kwargs: Any) -> C:
        """An instance of the class registered as ``name``, built with these arguments."""
        return self[name](*args, **kwargs)
