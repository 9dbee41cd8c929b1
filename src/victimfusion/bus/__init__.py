"""Nodes on a message bus (thesis 1.2, 5): the same node code in one process or many.

* :mod:`.transport` — :class:`LocalBus` (in-process, the default) and
  :class:`ZenohBus` (``victimfusion[bus]``; the core never imports Zenoh).
* :mod:`.topics` — the topic names; :mod:`.codec` — ROS 2 CDR and JSON.
* :mod:`.nodes` — the sensor, detector and world-model nodes.
* :mod:`.status` — ``nodes/<name>/status`` lines and who is stale.
* :mod:`.team` — the merge node: each robot's own world model, one object list.
* :mod:`.rmw_zenoh` — ROS 2's own Zenoh wire (keys, type hashes, attachments, tokens);
  :mod:`.ros2` — a ROS 2 robot's sensors in, markers and objects out on it.
"""

from .transport import Bus, LocalBus, Request, ZenohBus, key_matches, open_bus

__all__ = ["Bus", "LocalBus", "Request", "ZenohBus", "key_matches", "open_bus"]
