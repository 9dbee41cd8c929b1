"""The team station's merge node: each robot's own world model, one object list (thesis 5.5).

In the spirit of Hector's world model, each robot runs its own world model
(``victimfusion node world-a --prefix a/world``) and a merge node fuses what
they found (``victimfusion node team --robots a,b``), so the team station sees
one object list with stable ids, and a robot that loses its radio link keeps
its own world model.

The merge node takes each robot's latched ``<robot>/world/tracks`` and
``<robot>/world/objects``: the objects as inputs with their tracks. It runs
the exact same fusion code as a robot's world model:

1. Same-type tracks of *different* robots that agree (the eq. 4.9 score of
   their centres, ``d / (r_a + r_b)``, below ``feature_types.<t>.merge.
   max_score``; the same text for text types) are one track, weighted by their
   feature counts as :func:`victimfusion.tracking.merge.merge_rows` does (two
   robots saw the same face).
2. Those tracks go through :func:`victimfusion.fusion.search.fuse` with the
   config's rules (4.4), the object's position and probability through the
   config's methods (4.4.1, 4.4.2), and the ids through the world model's own
   :meth:`~victimfusion.world.WorldModel._assign_ids` (an object keeps its id
   while it keeps a track), because :class:`TeamModel` *is* a
   :class:`~victimfusion.world.WorldModel` whose tracks come from the robots.
3. The class: eq. 4.29 with ``classify.method: thesis``. With ``evidence``
   the looks and sightings live in the robots' trackers, so a team object
   takes the type and scores of the robot object that shares most of its
   tracks (eq. 4.29 when none is known yet, or for a verified object).

Operator verifications made at the station stay at the station: the merge
node answers ``world/verification`` exactly as a world model does (the reply
has the new verification id, and comes after the objects that include it; a
request needs the run's token, :mod:`~victimfusion.bus.authority`). With a run
folder each decision is in its journal (``journal.sqlite``, committed and synced)
before the reply, as the place and size it was given (an object's id is
resolved to the object's position and radius, with the verifications it
replaced as deletes before it), so ``node team --resume DIR`` after a crash
rebuilds the station's decisions before the robots' documents come in again;
the verification becomes a track of the team model's own verification
tracker and fuses with the robots' tracks, so it applies to the merged
object. It is not sent back to the robots: each robot
would fuse it again with its own tracks, and the team would count the
operator's one verification once per robot. A robot's own world model keeps
taking verifications on ``<robot>/world/verification`` (an operator at that
robot); the merge node sees them as that robot's verification tracks.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..errors import MessageError, VictimFusionError
from ..fusion.hypothesis import FusionTrack, Hypothesis
from ..fusion.objects import track_weight
from ..ids import TrackId
from ..messages import ObjectSnapshot
from ..runtime.merge import decision_reply
from ..world import WorldModel
from . import topics
from .status import NodeStatus
from .transport import Bus, Request

__all__ = ["TeamModel", "TeamNode", "TeamTrack", "merge_robot_tracks"]

IDLE_WAKE_S = 0.5  # nothing arrives: wake for the stop flag only


@dataclass(frozen=True)
class TeamTrack:
    """One track of the team: the agreeing same-type tracks of one or more robots.

    Attributes:
        id: The id of its first member (``a/face/1``): the fusion's id of it.
        feature_type: The feature type.
        position, radius, probability: The merged estimates.
        n_features, n_visible: Summed features; the larger looks.
        members: Every robot track id in it.
    """

    id: str
    feature_type: str
    position: tuple[float, float, float]
    radius: float
    probability: float
    n_features: int
    n_visible: int
    members: tuple[str, ...]
    text: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "feature_type": self.feature_type,
                "position": list(self.position), "radius": self.radius,
                "probability": self.probability, "n_features": self.n_features,
                "n_visible": self.n_visible, "text": self.text, "members": list(self.members)}


def _robot_tracks(robot: str, doc: dict[str, Any]) -> list[dict[str, Any]]:
    try:
        tracks = list(doc["tracks"])
        return [{**t, "id": f"{robot}/{t['id']}", "robot": robot} for t in tracks]
    except (KeyError, TypeError) as exc:
        raise MessageError(f"{robot}/world/tracks: not a tracks document: {exc}") from None


def merge_robot_tracks(config: Config, documents: dict[str, dict[str, Any]]) -> list[TeamTrack]:
    """The team's tracks from each robot's ``tracks`` document (step 1 of the module doc).

    Args:
        config: The team's config (``feature_types.<t>.merge.max_score``, ``text_match``).
        documents: robot name -> its world model's tracks document.

    Returns:
        The team tracks in config type order, then by robot and track id.

    Raises:
        MessageError: a document that is not a tracks document.
    """
    order = {name: k for k, name in enumerate(config.feature_types)}
    rows = [t for robot in sorted(documents) for t in _robot_tracks(robot, documents[robot])
            if t.get("feature_type") in order]
    rows.sort(key=lambda t: (order[t["feature_type"]], t["robot"]))
    parent = list(range(len(rows)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    pos = np.array([t["position"] for t in rows], dtype=float).reshape(-1, 3)
    for i, a in enumerate(rows):
        cfg = config.feature_types[a["feature_type"]]
        for j in range(i + 1, len(rows)):
            b = rows[j]
            if b["feature_type"] != a["feature_type"] or b["robot"] == a["robot"]:
                continue
            if cfg.text_match and a.get("text") != b.get("text"):
                continue
            score = float(np.linalg.norm(pos[i] - pos[j])) / max(
                float(a["radius"]) + float(b["radius"]), 1e-12)  # eq. 4.9
            if score < cfg.merge.max_score:
                parent[root(j)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in range(len(rows)):
        groups.setdefault(root(i), []).append(i)
    out = []
    for members in sorted(groups.values()):
        ts = [rows[i] for i in members]
        n = np.array([max(int(t["n_features"]), 1) for t in ts], dtype=float)
        w = n / n.sum()  # feature-count weighted, as merge_rows
        out.append(TeamTrack(
            id=ts[0]["id"], feature_type=ts[0]["feature_type"],
            position=tuple(float(c) for c in w @ pos[members]),  # type: ignore[arg-type]
            radius=float(w @ np.array([float(t["radius"]) for t in ts])),
            probability=max(float(t["probability"]) for t in ts),
            n_features=int(sum(int(t["n_features"]) for t in ts)),
            n_visible=max(int(t["n_visible"]) for t in ts),
            members=tuple(t["id"] for t in ts), text=ts[0].get("text")))
    return out


class TeamModel(WorldModel):
    """A world model whose feature tracks are the robots' (steps 2 and 3 of the module doc).

    Its own trackers take only the station's verifications (:meth:`handle`);
    :meth:`set_robot` gives it a robot's latest documents, :meth:`refuse` runs a
    fusion cycle.

    Args:
        config: The team's config (the robots' fusion rules: use the same).
    """

    def __init__(self, config: Config) -> None:
        from ..runtime.maps import MapOcclusion

        super().__init__(config, occlusion=MapOcclusion())  # no map: no occlusion
        self.robot_classes = self._evidence is not None
        self._evidence = None  # looks and sightings stay in the robots' trackers
        self.robot_tracks: dict[str, dict[str, Any]] = {}
        self.robot_objects: dict[str, dict[str, Any]] = {}
        self.team_tracks: list[TeamTrack] = []
        self._members: dict[str, tuple[str, ...]] = {}

    def set_robot(self, robot: str, tracks: dict[str, Any] | None = None,
                  objects: dict[str, Any] | None = None) -> None:
        """Keep ``robot``'s latest tracks and/or objects document.

        Raises:
            MessageError: a document that is not one.
        """
        if tracks is not None:
            _robot_tracks(robot, tracks)  # check it
            self.robot_tracks[robot] = tracks
            if isinstance(tracks.get("stamp"), (int, float)):
                self.stamp = max(self.stamp or 0.0, float(tracks["stamp"]))
        if objects is not None:
            if not isinstance(objects.get("objects"), list):
                raise MessageError(f"{robot}/world/objects: not an objects document")
            self.robot_objects[robot] = objects

    def refuse(self) -> tuple[ObjectSnapshot, ...]:
        """One fusion cycle over the robots' tracks and the station's verifications."""
        self.team_tracks = merge_robot_tracks(self.config, self.robot_tracks)
        self._members = {t.id: t.members for t in self.team_tracks}
        self._object_cache = {}  # a robot's class can change without a track changing
        return self._fuse()

    def fusion_tracks(self) -> list[FusionTrack]:
        # the station's verification tracks, then the robots' merged ones; keys are
        # their places in this list (the world model's own keys may be type << 40 | n)
        own = [replace(t, key=k) for k, t in enumerate(super().fusion_tracks())]
        order = {name: k for k, name in enumerate(self.config.feature_types)}
        method = self.config.fusion.position_method
        out = list(own)
        for t in self.team_tracks:
            cfg = self.config.feature_types[t.feature_type]
            out.append(FusionTrack(
                key=len(out), id=t.id, type_index=order[t.feature_type], position=t.position,
                radius=t.radius, probability=t.probability,
                weight=track_weight(method, cfg.fusion_weight, t.radius)))
        return out

    def _make_object(
        self,
        h: Hypothesis,
        evidence: dict[str, tuple[int, int]] | None = None,
        attributes: dict[str, float] | None = None,
    ) -> ObjectSnapshot:
        obj = super()._make_object(h, evidence, attributes)
        members = tuple(m for t in h.tracks for m in self._members.get(t.id, (t.id,)))
        return replace(obj, tracks=members)

    def _classify(
        self,
        h: Hypothesis,
        evidence: dict[str, tuple[int, int]] | None = None,
        attributes: dict[str, float] | None = None,
    ) -> tuple[str, dict[str, float]]:
        names = self._rules.type_names
        verified = any(self.trackers[names[t.type_index]].config.verification for t in h.tracks)
        if not self.robot_classes or verified:
            return super()._classify(h, evidence, attributes)
        members = {m for t in h.tracks for m in self._members.get(t.id, (t.id,))}
        best: tuple[int, float, str, dict[str, float]] | None = None
        for robot, doc in sorted(self.robot_objects.items()):
            for o in doc.get("objects", []):
                shared = len(members & {f"{robot}/{tid}" for tid in o.get("tracks", [])})
                if shared and (best is None or (shared, o["probability"]) > best[:2]):
                    best = (shared, float(o["probability"]), str(o["type"]),
                            {k: float(v) for k, v in o.get("scores", {}).items()})
        if best is None:
            return super()._classify(h, evidence, attributes)  # eq. 4.29 until one is heard
        return best[2], best[3]

    def tracks(self, include_tentative: bool = False) -> list[Any]:
        return [*super().tracks(include_tentative), *self.team_tracks]


class TeamNode:
    """The merge node on the bus: the robots' world models in, the team's objects out.

    Publishes ``world/tracks`` and ``world/objects`` (latched) after each fusion
    cycle and answers ``world/verification`` (the station's verifications).

    Args:
        bus: Where to listen and publish.
        config: The team's config (the same fusion rules as the robots').
        robots: The robots whose ``<robot>/world`` it merges.
        out_dir: Write ``tracks.json``/``objects.json`` here after each cycle.
        report: Gets one line per problem.
        name: The node's name.
        token: The decision token a station verification must carry
            (:mod:`~victimfusion.bus.authority`); None: ``$VICTIMFUSION_TOKEN`` or a new one.
        resume: Take the decisions of the journal in ``out_dir`` first (after a crash).

    Raises:
        ConfigError: no robot, or a robot name that is no key chunk.
        JournalError: ``resume`` without a journal in ``out_dir``, a damaged one, or a
            new run into a folder that has one.
    """

    kind = "world"

    def __init__(self, bus: Bus, config: Config, robots: Sequence[str],
                 out_dir: Path | None = None, report: Callable[[str], None] | None = None,
                 name: str = "team", token: str | None = None,
                 resume: bool = False) -> None:
        from ..errors import ConfigError
        from .authority import DecisionAuthority, decision_token

        if not robots:
            raise ConfigError("team: name the robots whose world models it merges (--robots a,b)")
        self.prefixes = {r: topics.world_prefix(f"{r}/world") for r in robots}
        self.bus, self.config, self.name, self.out_dir = bus, config, name, out_dir
        self.report = report or (lambda line: None)
        self.stop = threading.Event()
        self.model = TeamModel(config)
        self.status = NodeStatus(bus, name, self.kind)
        self.status.extra["robots"] = list(robots)
        self.token, self.token_made = decision_token(token)
        self.authority = DecisionAuthority(self.token, self._refused)
        self.inbox: queue.Queue[tuple[str, str, Any]] = queue.Queue(config.bus.feature_queue)
        self.objects = b'{"objects": []}'
        self.tracks = b'{"tracks": []}'
        for robot, prefix in self.prefixes.items():
            bus.subscribe(f"{prefix}/tracks", self._on("tracks", robot))
            bus.subscribe(f"{prefix}/objects", self._on("objects", robot))
        self.journal = self._open_journal(robots, resume)
        bus.serve(topics.WORLD_VERIFICATION, self._on_verification)
        bus.serve(topics.WORLD_OBJECTS, self._serve(lambda: self.objects))
        bus.serve(topics.WORLD_TRACKS, self._serve(lambda: self.tracks))

    def _open_journal(self, robots: Sequence[str], resume: bool) -> Any:
        """The station's journal in ``out_dir`` (None without one); on a resume its
        decisions are taken first."""
        from ..runtime.journal import (
            JOURNAL_FILE,
            Journal,
            JournalError,
            check_journal,
            journal_inputs,
        )

        if self.out_dir is None:
            if resume:
                raise JournalError("team: --resume needs the run folder")
            return None
        path = self.out_dir / JOURNAL_FILE
        if resume:
            if not path.is_file():
                raise JournalError(f"{self.out_dir}: no {JOURNAL_FILE} to resume from")
            check_journal(self.out_dir, report=self.report)
            for item in journal_inputs(self.out_dir):
                try:
                    self.model.handle(item.message)
                except MessageError as exc:
                    self.report(f"{item.where}: skipped: {exc}")
        elif path.exists():
            raise JournalError(f"{self.out_dir}: has a journal of another run already; "
                               f"resume it with --resume {self.out_dir}, or choose another --out")
        meta = {"command": "node team", "source": {"kind": "bus"}, "robots": list(robots),
                "config": self.config.model_dump(mode="json")}
        journal = Journal(self.out_dir, meta)
        journal.start(self.model)
        return journal

    def _journal(self, message: dict[str, Any], update: Any) -> None:
        """The decision on disk (synced) as its place: deletes of what it replaced first."""
        from ..runtime.loop import Input
        from ..world import Update

        if self.journal is None or update.unchanged:
            return
        where = f"team/{self.name}"
        for gone in update.replaced:
            self.journal.update(
                Input(where, message={"stamp": message["stamp"], "verification": {
                    "action": "delete", "id": gone}}),
                Update(update.stamp, "verification_delete", track_id=gone))
        if update.kind == "verification_add":
            feature_type, number = TrackId.parse(str(update.track_id))
            t = self.model.trackers[feature_type].table
            row = int(np.flatnonzero(t.number == number)[0])
            message = {"stamp": message["stamp"], "verification": {
                "action": "add", "type": feature_type,
                "position": [float(c) for c in t.position[row]], "radius": float(t.radius[row])}}
        self.journal.update(Input(where, message=message), update)

    @staticmethod
    def _serve(current: Callable[[], bytes]) -> Callable[[Request], None]:
        def answer(request: Request) -> None:
            request.reply(current())
            request.finish()
        return answer

    def _put(self, item: tuple[str, str, Any]) -> None:
        try:
            self.inbox.put_nowait(item)
        except queue.Full:
            self.status.dropped[item[0]] += 1
            if item[0] == "verification":
                item[2].reply(json.dumps({"ok": False, "error": "team queue full; send the "
                                          "verification again"}).encode())
                item[2].finish()

    def _on(self, kind: str, robot: str) -> Callable[[str, bytes, bytes | None], None]:
        def handler(key: str, payload: bytes, attachment: bytes | None) -> None:
            try:
                self._put((kind, robot, json.loads(payload)))
            except ValueError:
                self.status.error(f"{key}: not JSON")
        return handler

    def _on_verification(self, request: Request) -> None:
        checked = self.authority.check(request)  # without the token: answered and dropped
        if checked is not None:
            self._put(("verification", "", checked))

    def _refused(self, line: str) -> None:
        self.status.counts["verifications_refused"] += 1
        self.status.error(line)
        self.report(line)

    def _ask(self) -> None:
        """The robots' latched documents (a merge node started late catches up)."""
        for robot, prefix in self.prefixes.items():
            for kind in ("tracks", "objects"):
                for answer in self.bus.request(f"{prefix}/{kind}", timeout_s=1.0):
                    self._on(kind, robot)(f"{prefix}/{kind}", answer, None)

    def _take(self, kind: str, robot: str, value: Any) -> bool:
        """Handle one input; True when the team must fuse again."""
        if kind == "verification":
            req: Request = value
            try:
                message = json.loads(req.payload)
                update = self.model.handle(message)
                self._journal(message, update)  # on disk before the reply
                self._fuse()  # the reply comes after the objects that include it
                answer = decision_reply(update, self.model.objects())
            except (ValueError, VictimFusionError) as exc:
                answer = {"ok": False, "error": f"world/verification: {exc}"}
            req.reply(json.dumps(answer).encode())
            req.finish()
            return False
        try:
            self.model.set_robot(robot, **{kind: value})
        except MessageError as exc:
            self.status.error(str(exc))
            self.report(str(exc))
            return False
        self.status.counts["frames_in"] += 1
        return kind == "tracks" or self.model.robot_classes

    def _publish(self) -> None:
        from ..output import atomic_write_bytes, json_document

        self.objects = json_document(self.model.objects_document())
        self.tracks = json_document(self.model.tracks_document())
        self.bus.publish(topics.WORLD_TRACKS, self.tracks)
        self.bus.publish(topics.WORLD_OBJECTS, self.objects)
        self.status.counts["frames_out"] += 1
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(self.out_dir / "tracks.json", self.tracks)
            atomic_write_bytes(self.out_dir / "objects.json", self.objects)

    def _fuse(self) -> None:
        t0 = time.perf_counter()
        self.model.refuse()
        self.status.extra["fusion_ms"] = round(1000 * (time.perf_counter() - t0), 3)
        self._publish()

    def run(self) -> None:
        """Merge until :attr:`stop`: sleeps until a document or a verification arrives."""
        self.status.start()
        try:
            self._ask()
            self._publish()
            while not self.stop.is_set():
                try:
                    item = self.inbox.get(timeout=IDLE_WAKE_S)
                except queue.Empty:
                    continue
                again = self._take(*item)
                while True:  # what else arrived: one fusion cycle for all of it
                    try:
                        again = self._take(*self.inbox.get_nowait()) or again
                    except queue.Empty:
                        break
                if again:
                    self._fuse()
        finally:
            self._publish()
            while True:  # nobody waits for an answer that never comes
                try:
                    kind, _, value = self.inbox.get_nowait()
                except queue.Empty:
                    break
                if kind == "verification":
                    value.reply(json.dumps({"ok": False, "error": "team stopped"}).encode())
                    value.finish()
            if self.journal is not None:
                self.journal.finish(self.model, None)  # type: ignore[arg-type]
            self.status.stop()
