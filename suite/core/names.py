"""Names that users and stored files give: what becomes a path component stays one, and what is written
into a table stays one line. A results directory or an experiment file that somebody else wrote must not
put a run outside `--results`, nor a row into a report."""

from __future__ import annotations

import re
import unicodedata

from suite.core.errors import UsageError, shown

CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")
"""Control characters, newlines and Unicode line separators."""
INVISIBLE = re.compile(r"[\u00ad\u061c\u115f\u1160\u180e\u200b-\u200f\u202a-\u202e\u2060-\u2069\u3164\ufeff\uffa0]")
"""Invisible and direction-changing characters (zero-width spaces and joiners, the bidirectional marks,
embeddings, overrides and isolates, the byte-order mark): a name that holds one reads as another name."""
MAX_NAME_BYTES = 100
"""The longest path component a name may become, in UTF-8 bytes: well under the 255 of common filesystems,
so that a run directory's own files (``.status.json.<random>.tmp``) still fit beside it."""


UNSEEN = re.compile(r"[\u034f\u115f\u1160\u17b4\u17b5\u180b-\u180d\u2800\u3164\ufe00-\ufe0f\uffa0"
                    r"\U000e0100-\U000e01ef]")
"""Characters that do not show though they are no format character: the combining grapheme joiner, the
variation selectors, the Hangul fillers, the blank Braille pattern."""
SCRIPTS_TOGETHER = frozenset({"CJK", "HIRAGANA", "KATAKANA"})
"""Scripts that one word of a language writes together (Japanese); any other mix in one word is refused."""


def _script(character: str) -> str:
    return unicodedata.name(character, "UNKNOWN").split()[0]


def check_one_line(text: str, what: str) -> str:
    """`text` unchanged, or UsageError where it is not one line of characters that show as what they are: no
    control, format, invisible or non-ASCII space character, composed (NFC, so that two spellings of one name
    are one name), and no word mixing scripts (a Cyrillic 'е' in 'rеinforce')."""
    if not isinstance(text, str):
        raise UsageError(f"{what} must be a string, got {shown(text)}")
    bad = CONTROL.search(text)
    if bad:
        raise UsageError(f"{what} {shown(text)} must be one line without control characters (found {bad.group()!r})")
    hidden = INVISIBLE.search(text) or UNSEEN.search(text) or next(
        (m for m in re.finditer(r"\S", text) if unicodedata.category(m.group()) in ("Cf", "Zs")), None) or next(
        (m for m in re.finditer(r"\s", text) if m.group() != " "), None)
    if hidden:
        raise UsageError(f"{what} {shown(text)} holds an invisible or direction-changing character "
                         f"(U+{ord(hidden.group()):04X}): a name must read as what it is")
    composed = unicodedata.normalize("NFC", text)
    if composed != text:
        raise UsageError(f"{what} {ascii(text)} is not in Unicode's composed form (NFC): write it as "
                         f"{ascii(composed)}, so that two spellings of one name are one name")
    for word in re.findall(r"[^\W\d_]+", text):
        scripts = {_script(c) for c in word}
        if len(scripts) > 1 and not scripts <= SCRIPTS_TOGETHER:
            raise UsageError(f"{what} {shown(text)} mixes scripts in one word ({', '.join(sorted(scripts)).lower()} "
                             f"in {shown(word)}): a letter of another script that looks alike makes another name")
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
