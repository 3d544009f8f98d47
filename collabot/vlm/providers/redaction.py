"""Keeping a provider's key out of everything stored or printed, in one function.

Removing the exact key is not enough: a provider refusing a key echoes it back masked (OpenAI's 401
says ``Incorrect API key provided: sk-abc1****************wxyz``), and an error text folded or cut
to one line may hold only a piece of it. ``redact`` therefore removes the key, every piece of it of
``MIN_FRAGMENT`` or more characters, a masked echo of it (a run of its first characters, a mask of
``*``, ``.`` or ``…``, a run of its last characters), and any masked key-like token (four or more
``*`` joined to key-like characters), whichever key it came from.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Iterator

MARK = "[redacted]"
MIN_FRAGMENT = 6  # a piece of the key this long or longer is removed wherever it appears
MIN_ECHO_END = 2  # the fewest of the key's first (and last) characters a masked echo must show
_KEYISH = r"A-Za-z0-9_\-"
# possessive and anchored at the token's start, so a 10 MB reply is scanned in linear time
_GENERIC_MASK = re.compile(rf"(?<![{_KEYISH}])(?:[{_KEYISH}]++\*{{4,}}[{_KEYISH}]*+|\*{{4,}}+[{_KEYISH}]++)")
_MASK = re.compile(r"[*.…]{3,}|…")
_TOKEN_END = re.compile(rf"[{_KEYISH}]+\Z")
_TOKEN_START = re.compile(rf"[{_KEYISH}]+")

Span = tuple[int, int]


def redact(text: str, secret: str | None) -> str:
    """``text`` with the key ``secret``, its pieces and masked echoes (of it or of any key) replaced by
    ``MARK``; without a secret, masked key-like tokens are still removed."""
    spans = [match.span() for match in _GENERIC_MASK.finditer(text)]
    if secret:
        spans += [*_fragments(text, secret), *_masked_echoes(text, secret)]
    return _replace(text, spans)


@functools.lru_cache(maxsize=8)
def _fragment_pattern(secret: str) -> re.Pattern[str]:
    """Every distinct ``MIN_FRAGMENT``-character piece of the key (the key itself when shorter)."""
    size = min(MIN_FRAGMENT, len(secret))
    pieces = sorted({secret[i:i + size] for i in range(len(secret) - size + 1)})
    return re.compile("|".join(map(re.escape, pieces)))


def _fragments(text: str, secret: str) -> Iterator[Span]:
    """The windows of ``text`` that are pieces of the key. A longer piece is the union of its windows,
    so every window is found (overlapping ones too) and the spans merge later."""
    pattern = _fragment_pattern(secret)
    match = pattern.search(text)
    while match is not None:
        yield match.span()
        match = pattern.search(text, match.start() + 1)


def _masked_echoes(text: str, secret: str) -> Iterator[Span]:
    """Each mask run with the key's first characters right before it and its last characters right
    after it, the most of each that match."""
    first, last = secret[:MIN_ECHO_END], secret[-MIN_ECHO_END:]
    for mask in _MASK.finditer(text):
        start, end = mask.span()
        before = _TOKEN_END.search(text, max(0, start - len(secret)), start)
        after = _TOKEN_START.match(text, end, end + len(secret))
        if before is None or after is None or first not in before.group() or last not in after.group():
            continue  # the usual case (an ellipsis in prose), told cheaply
        head, tail = _shown_head(before.group(), secret), _shown_head(after.group()[::-1], secret[::-1])
        if head and tail:
            yield start - head, end + tail


def _shown_head(token: str, secret: str) -> int:
    """How many of the key's first characters ``token`` ends with (at least ``MIN_ECHO_END``, fewer
    than the whole key), else 0; on reversed strings, how many of its last ones a token starts with."""
    return next((n for n in range(min(len(token), len(secret) - 1), MIN_ECHO_END - 1, -1)
                 if token.endswith(secret[:n])), 0)


def _replace(text: str, spans: list[Span]) -> str:
    """``text`` with each union of overlapping or touching ``spans`` replaced by one ``MARK``."""
    merged: list[Span] = []
    for start, end in sorted(spans):
        if merged and start <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], end))
        else:
            merged.append((start, end))
    parts, done = [], 0
    for start, end in merged:
        parts += [text[done:start], MARK]
        done = end
    return "".join([*parts, text[done:]])
