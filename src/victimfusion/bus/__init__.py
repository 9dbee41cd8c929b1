"""Nodes on a message bus (thesis 1.2, 5): the same node code in one process or many.

* :mod:`.transport` — :class:`LocalBus` (in-process, the default) and
  :class:`ZenohBus` (``victimfusion[bus]``; the core never imports Zenoh).
* :mod:`.topics` — the topic names; :mod:`.codec` — ROS 2 CDR and JSON.
* :mod:`.nodes` — the sensor, detector and world-model nodes.
* :mod:`.status` — ``nodes/<name>/status`` lines and who is stale.
"""

from .transport import Bus, LocalBus, Request, ZenohBus, key_matches, open_bus

__all__ = ["Bus", "LocalBus", "Request", "ZenohBus", "key_matches", "open_bus"]
