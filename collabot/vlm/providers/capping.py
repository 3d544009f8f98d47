"""How much of a reply is kept: a model (or a broken server) can send megabytes, and every stored
copy of a reply (the response cache, the exchange log, a selection's raw answer) keeps at most
``REPLY_CAP_CHARS`` of it, ending in a marker that says how much was cut.

The cap is far above what the answer parsers accept (``collabot.vlm.parsing.MAX_ANSWER_CHARS``), so
a capped reply is judged exactly like the whole one: a rerun answered from the cache goes the same
way as the run that saw the whole reply.
"""

from __future__ import annotations

REPLY_CAP_CHARS = 64 * 1024
MARKER_ROOM = 64  # kept free for the marker, so a capped text is within the cap and capping it again changes nothing
CUT_MARKER = "\n[... {cut} characters cut]"


def cap_reply(text: str) -> str:
    """``text`` if it is within ``REPLY_CAP_CHARS``, else its start and a marker with the count cut."""
    if len(text) <= REPLY_CAP_CHARS:
        return text
    keep = REPLY_CAP_CHARS - MARKER_ROOM
    return text[:keep] + CUT_MARKER.format(cut=len(text) - keep)
