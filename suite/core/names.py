"""Names that users and stored files give: what becomes a path component stays one, and what is written
into a table stays one line. A results directory or an experiment file that somebody else wrote must not
put a run outside `--results`, nor a row into a report."""

from __future__ import annotations

import re

from suite.core.errors import UsageError, shown

CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")
"""Control characters, newlines and Unicode line separators."""
INVISIBLE = re.compile(r"[\u00ad\u061c\u115f\u1160\u180e\u200b-\u200f\u202a-\u202e\u2060-\u2069\u3164\ufeff\uffa0]")
"""Invisible and direction-changing characters (zero-width spaces and joiners, the bidirectional marks,
embeddings, overrides and isolates, the byte-order mark): a name that holds one reads as another name."""
MAX_NAME_BYTES = 100
"""The longest path component a name may become, in UTF-8 bytes: well under the 255 of common filesystems,
so that a run directory's own files (``.status.json.<random>.tmp``) still fit beside it."""


def check_one_line(text: str, what: str) -> str:
    """`text` unchanged, or UsageError where it is not one line of printable characters."""
    if not isinstance(text, str):
        raise UsageError(f"{what} must be a string, got {shown(text)}")
    bad = CONTROL.search(text)
    if bad:
        raise UsageError(f"{what} {shown(text)} must be one line without control characters (found {bad.group()!r})")
    hidden = INVISIBLE.search(text)
    if hidden:
        raise UsageError(f"{what} {shown(text)} holds an invisible or direction-changing character "
                         f"(U+{ord(hidden.group()):04X}): a name must read as what it is")
    return text


def check_path_component(text: str, what: str) -> str:
    """`text` unchanged, or UsageError where it would not be exactly one directory name below its parent."""
    check_one_line(text, what)
    if not text or text in (".", "..") or text.startswith(".") or "/" in text or "\\" in text:
        raise UsageError(f"{what} {shown(text)} must be one path component: not empty, no '/' or '\\', "
                         "not starting with '.'")
    if len(text.encode()) > MAX_NAME_BYTES:
        raise UsageError(f"{what} {shown(text)} is {len(text.encode())} bytes long: a name that becomes a "
                         f"directory holds at most {MAX_NAME_BYTES}")
    return text


def one_line(text: str) -> str:
    """`text` with every control character a space: for names read back from stored files."""
    return CONTROL.sub(" ", text)


MARKDOWN_ESCAPES = str.maketrans({"|": "\\|", "`": "\\`", "<": "&lt;", ">": "&gt;"})
"""What stored text must not be in a report: a pipe splits a table row, a backtick opens code, < and > make HTML
(`<img src=x onerror=...>`); a newline or an escape byte is already a space (`one_line`)."""
PLAIN_ID = re.compile(r"[0-9A-Za-z._-]{1,80}")
"""A commit or a code digest as the suite records them (hex, perhaps marked -dirty; 'unknown' without git):
letters, digits, dots, dashes and underscores, nothing that Markdown or a terminal reads as markup."""


def markdown_cell(text: str) -> str:
    """`text` from a stored file, safe in a report's Markdown (a table cell, a heading, a paragraph): one line,
    without control characters, its pipes and backticks escaped and no HTML. The one function every stored text
    passes through on its way into a report."""
    return one_line(str(text)).translate(MARKDOWN_ESCAPES)


def plain_id(text: object, width: int | None = None) -> str:
    """A recorded commit or digest (cut to `width`) where it reads as one, else 'unreadable' (its text is never
    shown)."""
    text = str(text)
    if not PLAIN_ID.fullmatch(text):
        return "unreadable"
    return text[:width] if width else text
