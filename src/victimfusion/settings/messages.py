"""The settings of what the world model accepts of a stream (``messages``)."""

from __future__ import annotations

from pydantic import Field, model_validator

from .types import Number, SettingsModel

__all__ = ["MessagesConfig"]


class MessagesConfig(SettingsModel):
    """What the world model accepts of a stream beyond a message's own form.

    ``probability_band``: ``p_seen`` and ``p_unseen`` of a batch must lie in
    [min, max]; outside it one message moves a track's probability so far
    (``p_unseen: 1e-300``) that a long-confirmed victim is deleted at once.
    ``max_stamp_jump``: seconds a stamp may lie from the stream's time (the
    latest stamp so far), ahead or behind; None accepts any jump.
    """

    probability_band: tuple[Number, Number] = Field(
        default=(0.01, 0.99),
        description="[min, max] a batch's p_seen and p_unseen must lie in (0 < min < max < 1); "
        "outside it one message could delete a long-confirmed victim at once.",
    )
    max_stamp_jump: Number | None = Field(
        default=3600.0, gt=0.0, le=1.0e11,
        description="Seconds a message's stamp may lie from the stream's time (the latest stamp "
        "so far), ahead or behind (s, > 0); null accepts any jump.",
    )

    @model_validator(mode="after")
    def _band(self) -> MessagesConfig:
        lo, hi = self.probability_band
        if not 0.0 < lo < hi < 1.0:
            raise ValueError(
                f"probability_band must be [min, max] with 0 < min < max < 1, got [{lo}, {hi}]"
            )
        return self
