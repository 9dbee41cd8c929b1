"""Read an MCAP file back as a viewer would: every channel decoded (protobuf and JSON)."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from mcap.decoder import DecoderFactory as _DecoderFactory
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory


class JsonDecoderFactory(_DecoderFactory):
    """Decodes JSON channels (``message_encoding`` json)."""

    def decoder_for(self, message_encoding: str, schema: Schema | None):
        if message_encoding != "json":
            return None
        return lambda data: json.loads(data)


def read_mcap(path: str | Path) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, Any]]:
    """``{topic: [(log_time, decoded message), ...]}`` and ``{topic: (encoding, schema)}``.

    Every message of every channel is decoded; a channel nobody can decode raises.
    """
    messages: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    channels: dict[str, Any] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[ProtobufDecoderFactory(), JsonDecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None, "the MCAP file has no summary: it was not finished"
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            channels[channel.topic] = (channel.message_encoding, schema)
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            messages[channel.topic].append((message.log_time, decoded))
    return dict(messages), channels
