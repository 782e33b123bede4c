"""Fingerprints of a token sequence: k-grams, hashed, winnowed.

Schleimer, Wilkerson and Aiken's winnowing (SIGMOD 2003, the method behind MOSS):
hash every run of :data:`K` consecutive tokens (a *k-gram*), slide a window of
:data:`W` consecutive hashes along the sequence and keep the smallest of each window
(the rightmost on a tie).  Two sequences that share a run of at least ``K + W - 1``
tokens are then guaranteed to share a fingerprint, and a sequence of ``n`` tokens
keeps about ``2n / (W + 1)`` of them, wherever in it they are: the same code, moved
elsewhere, gives the same fingerprints.

Hashes are the same in every process (token texts go through CRC-32, never
:func:`hash` of a string, which Python salts per process), so fingerprints from
earlier years compare with this year's.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field

from grader.similarity.normalise import Token

#: tokens per k-gram: a statement is about 5 to 15 tokens, so one k-gram spans
#: roughly one or two statements
K = 10
#: hashes per winnowing window: every run of K + W - 1 = 14 shared tokens is seen
W = 5
MASK = (1 << 61) - 1
_TOKEN_IDS: dict[str, int] = {}


def _token_id(text: str) -> int:
    tid = _TOKEN_IDS.get(text)
    if tid is None:
        tid = _TOKEN_IDS[text] = zlib.crc32(text.encode("utf-8", "replace"))
    return tid


def kgram_hashes(toks: Sequence[Token], k: int = K) -> list[int]:
    """The hash of every k-gram of ``toks``, in order (``len(toks) - k + 1`` of them)."""
    ids = [_token_id(t.text) for t in toks]
    return [hash(tuple(ids[i : i + k])) & MASK for i in range(len(ids) - k + 1)]


@dataclass
class Fingerprints:
    """The winnowed hashes of one submission's function, and where each one is."""

    #: hash -> the source lines of every k-gram that gave it
    where: dict[int, list[tuple[int, ...]]] = field(default_factory=dict)
    tokens: int = 0

    @property
    def hashes(self) -> frozenset[int]:
        return frozenset(self.where)


def winnow(
    toks: Sequence[Token], template: frozenset[int] = frozenset(), k: int = K, w: int = W
) -> Fingerprints:
    """The fingerprints of ``toks``; k-grams whose hash is in ``template`` (the code
    every student was given) are never selected."""
    hashes = kgram_hashes(toks, k)
    fp = Fingerprints(tokens=len(toks))
    if not hashes:
        return fp
    chosen: set[int] = set()
    if len(hashes) < w:
        chosen.add(min(range(len(hashes)), key=lambda i: (hashes[i], -i)))
    for start in range(len(hashes) - w + 1):
        window = hashes[start : start + w]
        low = min(window)
        chosen.add(start + w - 1 - window[::-1].index(low))
    for i in sorted(chosen):
        h = hashes[i]
        if h in template:
            continue
        lines = tuple(sorted({t.line for t in toks[i : i + k] if t.line}))
        fp.where.setdefault(h, []).append(lines)
    return fp
