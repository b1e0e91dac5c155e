"""Whitespace-separated tokens of a text file, found and converted without a loop per line.

One numpy pass finds every token with its line number (:class:`Tokens`), and one
``numpy.fromstring`` call converts the selected tokens to numbers. Only when that conversion
fails does a loop look for the first bad token, to name it.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import MeshError

_SEPARATOR = np.zeros(256, bool)
_SEPARATOR[[9, 10, 11, 12, 13, 32]] = True  # tab, newline, vertical tab, form feed, CR, space

_NUMBER = re.compile(rb"[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|inf|infinity|nan)", re.IGNORECASE)


@dataclass
class Tokens:
    """Whitespace-separated tokens of a text: byte ranges, file line numbers and row table.

    ``first_line`` is the file line number of the text's first byte. A *row* is a line with at
    least one token; ``row_first`` is the index of its first token, ``row_width`` its token
    count and ``row_line`` its file line number.
    """

    data: bytes
    starts: np.ndarray
    ends: np.ndarray
    lines: np.ndarray
    row_first: np.ndarray
    row_width: np.ndarray
    row_line: np.ndarray

    @classmethod
    def of(cls, data: bytes, first_line: int = 1) -> Tokens:
        buf = np.frombuffer(data, np.uint8)
        separator = _SEPARATOR[buf]
        before = np.concatenate(([True], separator[:-1]))
        after = np.concatenate((separator[1:], [True]))
        starts = np.flatnonzero(~separator & before)
        ends = np.flatnonzero(~separator & after) + 1
        newlines = np.flatnonzero(buf == 10)
        lines = np.searchsorted(newlines, starts) + first_line
        row_first = np.flatnonzero(np.diff(lines, prepend=-1)) if len(lines) else lines
        row_width = np.diff(np.append(row_first, len(lines)))
        return cls(data, starts, ends, lines, row_first, row_width, lines[row_first])

    @property
    def count(self) -> int:
        return len(self.starts)

    def text(self, token: int, limit: int = 24) -> str:
        raw = self.data[self.starts[token] : self.ends[token]]
        shown = raw[:limit].decode("utf-8", errors="replace")
        return shown + ("..." if len(raw) > limit else "")

    def is_word(self, tokens: np.ndarray, word: bytes) -> np.ndarray:
        """Which of ``tokens`` (indices) are exactly ``word``."""
        buf = np.frombuffer(self.data, np.uint8)
        starts = self.starts[tokens]
        match = (self.ends[tokens] - starts) == len(word)
        for offset, byte in enumerate(word):
            position = np.minimum(starts + offset, len(buf) - 1)
            match &= buf[position] == byte
        return match

    def numbers(self, tokens: np.ndarray | None = None, ends: np.ndarray | None = None):
        """The selected tokens (all when None) as float64; ``ends`` may cut each token short
        (e.g. at the first ``/`` of an OBJ corner). Raises :class:`MeshError` naming the
        line of the first token that is not a number (see :func:`_report_bad_number`)."""
        whole = tokens is None and ends is None
        starts = self.starts if tokens is None else self.starts[tokens]
        if ends is None:
            ends = self.ends if tokens is None else self.ends[tokens]
        if len(starts) == 0:
            return np.empty(0)
        text = self.data if whole else _keep_ranges(self.data, starts, ends)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                values = np.fromstring(text, dtype=np.float64, sep=" ")
            except (ValueError, DeprecationWarning):
                values = None
        if values is None or len(values) != len(starts):
            raise self._bad_number(starts, ends)
        return values

    def numbers_except(self, skipped: np.ndarray) -> np.ndarray:
        """Every token but the ``skipped`` ones (indices, e.g. keywords already checked) as
        float64, in order. The skipped tokens' bytes are blanked in a copy of the text, which
        is parsed in one call: no gather of the kept tokens (3x faster than :meth:`numbers`
        for an ASCII STL, whose numbers are 12 of every 21 tokens). Raises as :meth:`numbers`
        does when a kept token is not a number."""
        inside = np.zeros(len(self.data) + 1, np.int8)
        inside[self.starts[skipped]] = 1
        inside[self.ends[skipped]] = -1  # tokens never touch: no end is another's start
        text = np.frombuffer(self.data, np.uint8).copy()
        text[np.cumsum(inside[:-1], dtype=np.int8).view(bool)] = ord(" ")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                values = np.fromstring(text.tobytes(), dtype=np.float64, sep=" ")
            except (ValueError, DeprecationWarning):
                values = None
        if values is None or len(values) != self.count - len(skipped):
            kept = np.setdiff1d(np.arange(self.count), skipped, assume_unique=True)
            return self.numbers(kept)  # raises, naming the line of the first bad token
        return values

    def _bad_number(self, starts: np.ndarray, ends: np.ndarray) -> MeshError:
        for start, end in zip(starts.tolist(), ends.tolist()):
            word = self.data[start:end]
            if not _NUMBER.fullmatch(word):
                line = int(np.searchsorted(self.starts, start, side="right") - 1)
                shown = word[:24].decode("utf-8", errors="replace") or "(nothing)"
                return MeshError(f"line {int(self.lines[line])}: {shown!r} is not a number")
        return MeshError("a value could not be read as a number")  # not reached in practice


def _keep_ranges(data: bytes, starts: np.ndarray, ends: np.ndarray) -> bytes:
    """The byte ranges [start, end) of ``data``, each followed by a space: one gather, in time
    proportional to the bytes kept."""
    index = np.int32 if len(data) < 2**31 - 1 else np.int64  # half the memory when it fits
    starts, ends = starts.astype(index), ends.astype(index)
    lengths = ends - starts
    spans = lengths + 1  # each range and its space
    offsets = np.cumsum(spans, dtype=np.int64).astype(index) - spans
    gather = np.repeat(starts - offsets, spans) + np.arange(int(spans.sum()), dtype=index)
    gather[offsets + lengths] = len(data)  # the appended space
    return np.append(np.frombuffer(data, np.uint8), np.uint8(32))[gather].tobytes()


def blank_comments(data: bytes, marker: int = ord("#")) -> bytes:
    """Replace every comment (from ``marker`` to the end of its line) with spaces."""
    buf = np.frombuffer(data, np.uint8)
    hashes = np.flatnonzero(buf == marker)
    if len(hashes) == 0:
        return data
    # Each comment ends at the next newline, or at the end of the text after the last one.
    newlines = np.append(np.flatnonzero(buf == 10), len(buf))
    line_ends = newlines[np.searchsorted(newlines, hashes)]
    keep = np.ones(len(buf), bool)
    if len(hashes) < 10_000:  # usually a few header lines: no pass over every byte
        for start, end in zip(hashes.tolist(), line_ends.tolist()):
            keep[start:end] = False
    else:
        marks = np.zeros(len(buf) + 1, np.int64)
        np.add.at(marks, hashes, 1)
        np.add.at(marks, line_ends, -1)
        keep = np.cumsum(marks[:-1]) == 0
    return np.where(keep, buf, np.uint8(32)).tobytes()
