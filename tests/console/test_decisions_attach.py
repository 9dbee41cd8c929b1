"""The operator's decision by object id lands on that object (thesis 4.6), or is refused."""

from __future__ import annotations

import pytest

from tests.helpers import batch
from victimfusion.errors import MessageError
from victimfusion.world import WorldModel


def _world() -> WorldModel:
    """A face + heat victim at (2, 0), a QR sheet at (2, 1.5), a heat source at (2, -1.5)."""
    world = WorldModel()
    for i in range(6):
        t = i * 0.5
        world.handle(batch(t, "face", [((2.0, 0.0, 0.3), 0.1)]))
        world.handle(batch(t, "heat", [((2.0, 0.05, 0.3), 0.1), ((2.0, -1.5, 0.3), 0.1)]))
        world.handle(batch(t, "qr", [((2.0, 1.5, 0.3), 0.05, "box 7")]))
    world.flush()
    return world


def _object(world: WorldModel, kind: str):
    return next(o for o in world.objects() if o.type == kind)


def _verify(world: WorldModel, kind: str, object_id: str):
    return world.handle({"stamp": world.stamp, "verification": {
        "action": "add", "type": kind, "object": object_id}})


@pytest.mark.parametrize("kind", ["false_victim", "verified_victim"])
def test_a_decision_on_a_qr_code_is_refused_by_name_and_changes_nothing(kind):
    world = _world()
    qr = _object(world, "qr_code")
    before = world.objects_document()
    with pytest.raises(MessageError, match=rf"'{qr.id}': a qr_code object cannot hold a {kind}"):
        _verify(world, kind, qr.id)
    world.flush()
    assert world.objects_document() == before
    assert not any(t.feature_type == kind for t in world.tracks())


@pytest.mark.parametrize("start, kind", [
    ("victim", "false_victim"), ("victim", "verified_victim"), ("heat_source", "false_victim"),
])
def test_a_decision_is_on_the_object_it_was_made_on(start, kind):
    world = _world()
    obj = _object(world, start)
    n_objects = len(world.objects())
    update = _verify(world, kind, obj.id)
    holder = next(o for o in update.objects if update.track_id in o.tracks)
    assert holder.type == kind
    assert set(obj.tracks) <= set(holder.tracks)  # the same object, now with the decision
    assert len(update.objects) == n_objects  # no object of its own beside it
