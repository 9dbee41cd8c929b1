"""The operator console: a web page to watch the search and confirm or reject victims (4.6).

* :class:`~victimfusion.console.session.ConsoleSession` — one console for one
  run: the server, the page's state, the journal and the operator's inbox.
* :mod:`~victimfusion.console.state` — what the page shows, kept by the loop (a Sink).
* :mod:`~victimfusion.console.server` — FastAPI routes, token, server-sent events.
* :mod:`~victimfusion.console.export` — victims.csv / victims.json / victims.png.

Needs ``pip install victimfusion[console]`` (FastAPI, uvicorn).
"""

from .session import ConsoleOptions, ConsoleSession

__all__ = ["ConsoleOptions", "ConsoleSession"]
