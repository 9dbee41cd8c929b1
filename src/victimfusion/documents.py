"""The output documents of a run as pydantic models, for their JSON schemas.

``objects.json`` and ``tracks.json`` (DESIGN.md, "Output of a run") are
written from :class:`~victimfusion.messages.ObjectSnapshot` /
:class:`~victimfusion.messages.TrackSnapshot`; these models describe the same
documents so that a viewer gets a schema with them (the MCAP and Foxglove
``/objects`` and ``/tracks`` channels carry ``model_json_schema()``) and a
reader can validate one (``ObjectsDocument.model_validate_json(text)``).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["ObjectRecord", "ObjectsDocument", "TrackRecord", "TracksDocument", "json_schema"]


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ObjectRecord(_Record):
    """One fused, classified object (thesis 4.4, 4.5)."""

    id: str = Field(description="Stable object id, e.g. object/2 (kept across fusion cycles).")
    type: str = Field(description="The object type of the highest score (eq. 4.29/4.30).")
    position: tuple[float, float, float] = Field(description="Position in the map frame [m].")
    radius: float = Field(ge=0.0, description="Radius [m] (4.4.1).")
    probability: float = Field(ge=0.0, le=1.0, description="Existence probability (4.4.2).")
    scores: dict[str, float] = Field(description="The score of every object type (eq. 4.29).")
    tracks: list[str] = Field(description="Ids of the feature tracks that form the object.")


class ObjectsDocument(_Record):
    """The objects of the last fusion cycle (``objects.json``)."""

    model_config = ConfigDict(extra="forbid", title="victimfusion.Objects")

    stamp: float | None = Field(description="Stream time of the document [s].")
    objects: list[ObjectRecord]


class TrackRecord(_Record):
    """One feature track that counts (thesis 4.3)."""

    id: str = Field(description="Track id, TYPE/NUMBER, e.g. face/3.")
    feature_type: str
    position: tuple[float, float, float] = Field(description="Position in the map frame [m].")
    radius: float = Field(ge=0.0, description="Radius [m] (4.3.1).")
    probability: float = Field(ge=0.0, le=1.0, description="Existence probability (4.3.2).")
    n_features: int = Field(ge=0, description="Features assigned to the track.")
    n_visible: int = Field(ge=0, description="Batches in which the track was in view.")
    text: str | None = Field(description="Decoded content (QR-like types), else null.")


class TracksDocument(_Record):
    """The feature tracks that count (``tracks.json``)."""

    model_config = ConfigDict(extra="forbid", title="victimfusion.Tracks")

    stamp: float | None = Field(description="Stream time of the document [s].")
    tracks: list[TrackRecord]


def json_schema(model: type[BaseModel]) -> dict[str, Any]:
    """The JSON schema of a document model (``model_json_schema()``, draft 2020-12)."""
    return model.model_json_schema()
