"""ROS 2's own Zenoh wire: what ``rmw_zenoh_cpp`` puts on Zenoh (ros2/rmw_zenoh, docs/design.md).

Implemented from the design document (section "Topic and Service name mapping
to Zenoh key expressions", "Graph Cache", "Publishers"), without a ROS 2
installation; it has not been tried against a live ROS 2 system.

* **Key expression** of a topic: ``<domain_id>/<fully qualified name without the
  leading slash>/<DDS type name>/<type hash>``, e.g. ``0/chatter/std_msgs::msg::
  dds_::String_/RIHS01_df66...``.
* **Type hash**: RIHS01 of REP-2011 (the design document's "REP-2016"):
  sha256 over the JSON of the type description (the type and every type it
  refers to, sorted by name; each field's name and ``type_id``, ``capacity``,
  ``string_capacity``, ``nested_type_name``; no default values, no constants),
  as ``rosidl_generator_type_description`` writes it. :func:`type_hash` builds
  the description from rosbags' message definitions (ROS 2 Jazzy's).
* **Payload**: the message in CDR (little endian, with the 4-byte
  encapsulation header), rosbags' serializer.
* **Attachment** of every sample: sequence number (int64 LE), source
  timestamp (int64 LE, the system time at publish in ns since the UNIX epoch,
  as rmw_zenoh's ``get_system_time_in_ns``), the gid's length (one byte, 16),
  the publisher's gid (16 bytes).
* **Publishers** (rmw_zenoh's ``rmw_publisher_data.cpp``): a zenoh-ext
  AdvancedPublisher; congestion control DROP unless the QoS is reliable *and*
  keep_all (then BLOCK); the reliability flag from the QoS. A transient_local
  publisher keeps a cache of its QoS depth and can be detected (publisher
  detection), and when it is also reliable it sends sporadic heartbeats
  (500 ms) so subscribers recover a missed last sample.
* **Subscriptions** (``rmw_subscription_data.cpp``): a zenoh-ext
  AdvancedSubscriber; a transient_local one asks for the history (its QoS
  depth, late joining publishers detected), so a ``/tf_static`` or ``/map``
  published before victimfusion started is received; reliable ones also
  recover missed samples from the publishers' heartbeats.
* **Liveliness tokens** (discovery, the graph cache): a node
  ``@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<node>``,
  a publisher (``MP``) or subscription (``MS``) ``@ros2_lv/<domain>/<zid>/<node
  id>/<entity id>/<kind>/<enclave>/<namespace>/<node>/<topic>/<type>/<hash>/<qos>``,
  names mangled (``/`` -> ``%``, ``%`` alone for an empty one). The gid of an
  entity is XXH3-128 of its token's key (rmw_zenoh's ``liveliness_utils.cpp``).
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

from ..errors import ConfigError, MessageError

__all__ = [
    "ADMIN_SPACE", "Attachment", "Qos", "RosNode", "dds_type_name", "decode_attachment",
    "encode_attachment", "entity_gid", "entity_token", "mangle", "node_token", "parse_token",
    "topic_key", "type_description", "type_hash", "typestore",
]

ADMIN_SPACE = "@ros2_lv"
ENTITY_KINDS = ("NN", "MP", "MS", "SS", "SC")
GID_SIZE = 16

# type_description_interfaces/msg/FieldType.msg: the ids of the primitive types, for the
# types of a .msg file as rosidl_adapter's msg->IDL conversion gives them: `char` becomes
# `uint8` (id 3, not FIELD_TYPE_CHAR 13) and `byte` `octet` (16). rosbags' own hasher keeps
# `char` as 13: its hashes of a type with a char field are not ROS 2's.
_TYPE_IDS = {
    "int8": 2, "uint8": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7, "int64": 8,
    "uint64": 9, "float32": 10, "float64": 11, "float128": 12, "char": 3, "wchar": 14,
    "bool": 15, "byte": 16, "octet": 16, "string": 17, "wstring": 18,
}
_NESTED = 1
_BOUNDED_STRING = 21
_BOUNDED_WSTRING = 22
# added to the element's id: a fixed array, a bounded and an unbounded sequence
_ARRAY, _BOUNDED_SEQUENCE, _UNBOUNDED_SEQUENCE = 48, 96, 144


@cache
def typestore() -> Any:
    """The ROS 2 Jazzy type store of rosbags (rmw_zenoh is tier 1 since Kilted; the
    types victimfusion uses are the same in Jazzy and Kilted)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _field_type(desc: Any, refer: Callable[[str], None]) -> dict[str, Any]:
    from rosbags.interfaces import Nodetype

    node, rest = desc
    add, capacity = 0, 0
    if node == Nodetype.ARRAY:
        (node, rest), capacity = rest
        add = _ARRAY
    elif node == Nodetype.SEQUENCE:
        (node, rest), bound = rest
        add, capacity = (_BOUNDED_SEQUENCE, bound) if bound else (_UNBOUNDED_SEQUENCE, 0)
    nested, string_capacity = "", 0
    if node == Nodetype.NAME and str(rest).endswith("/msg/wstring"):
        node, rest = Nodetype.BASE, ("wstring", 0)  # rosbags' .msg parser reads it as a name
    if node == Nodetype.NAME:
        type_id, nested = _NESTED, str(rest)
        refer(nested)
    else:
        name, bound = rest
        if name in ("string", "wstring") and bound:
            type_id = _BOUNDED_STRING if name == "string" else _BOUNDED_WSTRING
            string_capacity = int(bound)
        else:
            type_id = _TYPE_IDS[name]
    return {"type_id": type_id + add, "capacity": int(capacity),
            "string_capacity": string_capacity, "nested_type_name": nested}


def type_description(msgtype: str, store: Any = None) -> dict[str, Any]:
    """The type description of ``msgtype`` the RIHS01 hash is taken over (no default values).

    Args:
        msgtype: ``pkg/msg/Name``.
        store: A rosbags type store (default: :func:`typestore`).

    Returns:
        ``{"type_description": {...}, "referenced_type_descriptions": [...]}``.

    Raises:
        MessageError: a type the store does not know.
    """
    store = store or typestore()
    seen: dict[str, dict[str, Any]] = {}

    def describe(name: str) -> None:
        if name in seen:
            return
        try:
            _, fields = store.fielddefs[name]
        except KeyError:
            raise MessageError(f"ROS 2 type {name!r}: not in rosbags' type store") from None
        entry: dict[str, Any] = {"type_name": name, "fields": []}
        seen[name] = entry
        if not fields:  # rosidl gives an empty message one uint8 member
            from rosbags.interfaces import Nodetype

            fields = [("structure_needs_at_least_one_member", (Nodetype.BASE, ("uint8", 0)))]
        entry["fields"] = [{"name": fname, "type": _field_type(desc, describe)}
                           for fname, desc in fields]

    describe(msgtype)
    return {"type_description": seen[msgtype],
            "referenced_type_descriptions": [seen[n] for n in sorted(seen) if n != msgtype]}


@cache
def type_hash(msgtype: str, store: Any = None) -> str:
    """The RIHS01 type hash of ``msgtype`` (REP-2011), e.g. ``RIHS01_df66...`` for String.

    rosidl's ``calculate_type_hash``: ``json.dumps`` with ``", "`` and ``": "`` as
    separators, ASCII only, keys in the description's order, then sha256. Checked
    against rosidl's generator (tests/bus/data/rosidl_type_hashes.json).

    Args:
        msgtype: ``pkg/msg/Name``.
        store: A rosbags type store (default: :func:`typestore`).
    """
    text = json.dumps(type_description(msgtype, store), ensure_ascii=True, allow_nan=False,
                      separators=(", ", ": "), sort_keys=False)
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def dds_type_name(msgtype: str) -> str:
    """``sensor_msgs/msg/Image`` -> ``sensor_msgs::msg::dds_::Image_`` (its DDS name)."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def _check_topic(topic: str) -> str:
    if not topic.startswith("/") or "//" in topic or topic.endswith("/") or any(
            c in topic for c in "*$#?% "):
        raise ConfigError(f"ROS 2 topic {topic!r}: a fully qualified name is expected "
                          "(/camera/color/image_raw: starts with /, no empty or wild parts)")
    return topic


def topic_key(domain_id: int, topic: str, msgtype: str) -> str:
    """The Zenoh key of a ROS 2 topic: ``<domain>/<topic>/<dds type>/<type hash>``.

    Raises:
        ConfigError: ``topic`` is not a fully qualified ROS name.
    """
    return f"{int(domain_id)}/{_check_topic(topic)[1:]}/{dds_type_name(msgtype)}/" \
           f"{type_hash(msgtype)}"


def mangle(name: str) -> str:
    """A name as a token chunk: each ``/`` becomes ``%``; an empty or root name is ``%``."""
    name = "" if name == "/" else name
    return name.replace("/", "%") or "%"


@dataclass(frozen=True)
class Qos:
    """The QoS of an entity, as its liveliness token writes it (rmw_zenoh's ``qos_to_keyexpr``).

    Each value equal to rmw_zenoh's default (reliable, volatile, keep last, depth
    42, no deadline, lifespan or lease) is left empty: the design document's
    ``::,10:,:,:,,`` is a reliable, volatile keep-last-10 topic.
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        for name, allowed in (("reliability", ("reliable", "best_effort")),
                              ("durability", ("volatile", "transient_local")),
                              ("history", ("keep_last", "keep_all"))):
            if getattr(self, name) not in allowed:
                raise ConfigError(f"ROS 2 QoS {name} {getattr(self, name)!r}: accepted "
                                  f"{', '.join(allowed)}")
        if int(self.depth) < 1:
            raise ConfigError(f"ROS 2 QoS depth {self.depth}: at least 1")

    @property
    def latched(self) -> bool:
        """transient_local: late joiners get the last ``depth`` samples."""
        return self.durability == "transient_local"

    @property
    def reliable(self) -> bool:
        return self.reliability == "reliable"

    def keyexpr(self) -> str:
        rel = {"reliable": "", "best_effort": "2"}[self.reliability]
        dur = {"volatile": "", "transient_local": "1"}[self.durability]
        hist = {"keep_last": "", "keep_all": "2"}[self.history]
        depth = "" if self.depth == 42 else str(int(self.depth))
        return f"{rel}:{dur}:{hist},{depth}:,:,:,,"


def node_token(domain_id: int, zid: str, node_id: int, namespace: str, node: str,
               enclave: str = "/") -> str:
    """The liveliness token key of a ROS 2 node."""
    return "/".join([ADMIN_SPACE, str(domain_id), zid, str(node_id), str(node_id), "NN",
                     mangle(enclave), mangle(namespace), node])


def entity_token(domain_id: int, zid: str, node_id: int, entity_id: int, kind: str,
                 namespace: str, node: str, topic: str, msgtype: str, qos: Qos,
                 enclave: str = "/") -> str:
    """The liveliness token key of a publisher (``MP``) or subscription (``MS``)."""
    if kind not in ENTITY_KINDS[1:]:
        raise ConfigError(f"entity kind {kind!r}: accepted {', '.join(ENTITY_KINDS[1:])}")
    return "/".join([ADMIN_SPACE, str(domain_id), zid, str(node_id), str(entity_id), kind,
                     mangle(enclave), mangle(namespace), node, mangle(_check_topic(topic)),
                     dds_type_name(msgtype), type_hash(msgtype), qos.keyexpr()])


def parse_token(key: str) -> dict[str, Any]:
    """The parts of a liveliness token key (node or entity).

    Raises:
        MessageError: not a token in the design document's format.
    """
    parts = str(key).split("/")
    if len(parts) not in (9, 13) or parts[0] != ADMIN_SPACE or parts[5] not in ENTITY_KINDS \
            or any(not p for p in parts) or (parts[5] == "NN") != (len(parts) == 9):
        raise MessageError(f"{key!r}: not an rmw_zenoh liveliness token")

    def unmangle(chunk: str) -> str:
        return "/" if chunk == "%" else chunk.replace("%", "/")

    out: dict[str, Any] = {"domain_id": int(parts[1]), "zid": parts[2], "node_id": parts[3],
                           "entity_id": parts[4], "kind": parts[5], "enclave": unmangle(parts[6]),
                           "namespace": unmangle(parts[7]), "node": parts[8]}
    if len(parts) == 13:
        out.update(topic=unmangle(parts[9]), type=parts[10], type_hash=parts[11], qos=parts[12])
    return out


def entity_gid(token: str) -> bytes:
    """An entity's 16-byte gid: XXH3-128 of its token key, low 64 bits first, little endian."""
    import xxhash

    return xxhash.xxh3_128_intdigest(token.encode()).to_bytes(GID_SIZE, "little")


@dataclass(frozen=True)
class Attachment:
    """The attachment of an rmw_zenoh sample."""

    sequence: int
    stamp_ns: int
    gid: bytes


_ATTACHMENT = struct.Struct("<qqB")


def encode_attachment(sequence: int, stamp_ns: int, gid: bytes) -> bytes:
    """int64 LE sequence number, int64 LE source timestamp (ns), gid length (1 byte), gid."""
    if len(gid) != GID_SIZE:
        raise ValueError(f"a gid has {GID_SIZE} bytes, not {len(gid)}")
    return _ATTACHMENT.pack(sequence, stamp_ns, GID_SIZE) + bytes(gid)


def decode_attachment(data: bytes | None) -> Attachment:
    """The parts of an attachment.

    Raises:
        MessageError: not 33 bytes with a gid length of 16.
    """
    if data is None or len(data) != _ATTACHMENT.size + GID_SIZE:
        raise MessageError(f"rmw_zenoh attachment: {0 if data is None else len(data)} bytes, "
                           f"expected {_ATTACHMENT.size + GID_SIZE} (seq, stamp, gid)")
    seq, stamp, n = _ATTACHMENT.unpack_from(data)
    if n != GID_SIZE:
        raise MessageError(f"rmw_zenoh attachment: gid length {n}, expected {GID_SIZE}")
    return Attachment(seq, stamp, bytes(data[_ATTACHMENT.size:]))


class RosNode:
    """A ROS 2 node on a Zenoh session, as rmw_zenoh makes one: its token and its entities.

    Args:
        session: An open ``zenoh.Session``.
        domain_id: ``ROS_DOMAIN_ID``.
        name: The node's name.
        namespace: Its namespace (``/``: none).
    """

    def __init__(self, session: Any, domain_id: int, name: str, namespace: str = "/") -> None:
        if not name or any(c in name for c in "/%*$#? "):
            raise ConfigError(f"ROS 2 node name {name!r}: letters, digits and _ only")
        self.session, self.domain_id, self.name, self.namespace = (
            session, int(domain_id), name, namespace)
        self.zid = str(session.info.zid())
        self._ids = itertools.count(1)
        self.node_id = 0
        self.token_key = node_token(self.domain_id, self.zid, self.node_id, namespace, name)
        self._entities: list[Any] = [session.liveliness().declare_token(self.token_key)]
        self._lock = threading.Lock()

    def _token(self, kind: str, topic: str, msgtype: str, qos: Qos) -> str:
        with self._lock:
            entity_id = next(self._ids)
        return entity_token(self.domain_id, self.zid, self.node_id, entity_id, kind,
                            self.namespace, self.name, topic, msgtype, qos)

    def publisher(self, topic: str, msgtype: str, qos: Qos = Qos()) -> RosPublisher:
        """A publisher of ``msgtype`` on ``topic`` (its MP token is declared now)."""
        pub = RosPublisher(self, topic, msgtype, qos)
        self._entities.extend(pub.entities)
        return pub

    def subscription(self, topic: str, msgtype: str,
                     callback: Callable[[Any, Attachment | None, bytes], None],
                     qos: Qos = Qos(), on_error: Callable[[str], None] | None = None) -> Any:
        """Call ``callback(message, attachment, cdr)`` for each sample of ``topic``.

        A payload that is not ``msgtype`` in CDR goes to ``on_error`` (never raises
        in Zenoh's thread); a missing or malformed attachment gives ``None``.
        """
        key = topic_key(self.domain_id, topic, msgtype)
        token = self._token("MS", topic, msgtype, qos)
        store = typestore()

        def on_sample(sample: Any) -> None:
            payload = sample.payload.to_bytes()
            att = sample.attachment
            try:
                attachment = decode_attachment(att.to_bytes() if att is not None else None)
            except MessageError:
                attachment = None
            try:
                msg = store.deserialize_cdr(payload, msgtype)
            except Exception as exc:  # a broken CDR buffer
                if on_error is not None:
                    on_error(f"{key}: not a {msgtype} in CDR: {exc}")
                return
            callback(msg, attachment, payload)

        self._entities.append(declare_subscriber(self.session, key, on_sample, qos))
        self._entities.append(self.session.liveliness().declare_token(token))
        return token

    def close(self) -> None:
        """Undeclare the tokens, publishers and subscribers (the graph sees them go)."""
        for entity in reversed(self._entities):
            with contextlib.suppress(Exception):
                entity.undeclare()
        self._entities.clear()


# rmw_zenoh's SAMPLE_MISS_DETECTION_HEARTBEAT_PERIOD (ms) of a reliable transient_local publisher
HEARTBEAT_S = 0.5


def declare_subscriber(session: Any, key: str, on_sample: Callable[[Any], None],
                       qos: Qos) -> Any:
    """A zenoh-ext AdvancedSubscriber of ``key`` with rmw_zenoh's options for ``qos``.

    transient_local: the history of the publishers' caches (``qos.depth`` samples
    each, late joining publishers detected and asked too) and subscriber
    detection; reliable and transient_local: missed samples recovered from the
    publishers' heartbeats. Anything else: a plain subscription.
    """
    from zenoh import ext

    options: dict[str, Any] = {}
    if qos.latched:
        options.update(subscriber_detection=True, history=ext.HistoryConfig(
            detect_late_publishers=True, max_samples=int(qos.depth)))
        if qos.reliable:
            options["recovery"] = ext.RecoveryConfig(heartbeat=True)
    return ext.declare_advanced_subscriber(session, key, on_sample, **options)


def declare_publisher(session: Any, key: str, qos: Qos) -> Any:
    """A zenoh-ext AdvancedPublisher of ``key`` with rmw_zenoh's options for ``qos``.

    Congestion control DROP unless reliable and keep_all (BLOCK: the publisher
    waits rather than drop); reliability as the QoS says; transient_local: a
    cache of ``qos.depth`` samples for late joiners and publisher detection,
    plus sporadic heartbeats when reliable (missed samples are recovered).
    """
    import zenoh
    from zenoh import ext

    block = qos.reliable and qos.history == "keep_all"
    options: dict[str, Any] = {
        "congestion_control": zenoh.CongestionControl.BLOCK if block
        else zenoh.CongestionControl.DROP,
        "reliability": zenoh.Reliability.RELIABLE if qos.reliable
        else zenoh.Reliability.BEST_EFFORT,
    }
    if qos.latched:
        options.update(publisher_detection=True, cache=ext.CacheConfig(int(qos.depth)))
        if qos.reliable:
            options["sample_miss_detection"] = ext.MissDetectionConfig(
                sporadic_heartbeat=HEARTBEAT_S)
    return ext.declare_advanced_publisher(session, key, **options)


class RosPublisher:
    """A ROS 2 publisher: CDR payloads with the rmw_zenoh attachment on the topic's key."""

    def __init__(self, node: RosNode, topic: str, msgtype: str, qos: Qos) -> None:
        self.msgtype, self.qos = msgtype, qos
        self.key = topic_key(node.domain_id, topic, msgtype)
        self.token = node._token("MP", topic, msgtype, qos)
        self.gid = entity_gid(self.token)
        self.sequence = 0
        self._lock = threading.Lock()  # one sequence number per sample, whatever the thread
        self._store = typestore()
        self._pub = declare_publisher(node.session, self.key, qos)
        self.entities = [self._pub, node.session.liveliness().declare_token(self.token)]

    def publish(self, msg: Any) -> bytes:
        """Serialise ``msg`` (a rosbags message of ``msgtype``) and put it; returns the CDR."""
        cdr = bytes(self._store.serialize_cdr(msg, self.msgtype))
        self.publish_cdr(cdr)
        return cdr

    def publish_cdr(self, cdr: bytes) -> None:
        """Put CDR bytes with the next sequence number (rmw_zenoh counts from 1) and the
        system time now as the source timestamp (rmw_zenoh's, whatever the message's stamp)."""
        with self._lock:
            self.sequence += 1
            self._pub.put(cdr, attachment=encode_attachment(self.sequence, time.time_ns(),
                                                            self.gid))
