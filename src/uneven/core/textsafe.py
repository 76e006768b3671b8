"""Text from an input, made safe for each format it is written into.

The rule: every text that comes from an input (a scenario or robot name, a
URDF link name, an override, a ``--name`` option, a column of a damaged
output) is escaped here for the format it goes into, never pasted raw:

- :func:`toml_string`, :func:`toml_comment`: a robot file (``import-urdf``);
- :func:`script_json`, :func:`html_text`: the viewer's ``animation.html``
  (JSON inside ``<script>``, and HTML text);
- :func:`xml_attr`, :func:`xml_comment`: an MJCF scene (``export-mjcf``);
- :func:`figure_text`: Matplotlib titles and labels (no mathtext from inputs, bounded length);
- :func:`csv_header`: a CSV header cell (one line);
- :func:`one_line`: a terminal line (errors, progress).

Each function returns text that the format's own reader gives back as the
input (TOML, JSON, XML, CSV), or as the input shown literally (figures,
terminal, comments), so a test re-reads what was written.
"""

from __future__ import annotations

import json
import unicodedata
from typing import Any

#: Unicode categories that never appear raw in an output: controls, lone surrogates, line/paragraph separators
_UNSAFE_CATEGORIES = {"Cc", "Cs", "Zl", "Zp"}


def _unsafe(c: str) -> bool:
    return unicodedata.category(c) in _UNSAFE_CATEGORIES


def _u(c: str) -> str:
    return f"\\u{ord(c):04x}" if ord(c) <= 0xFFFF else f"\\U{ord(c):08x}"


def one_line(text: str) -> str:
    """``text`` on one terminal line: every control character, separator or lone surrogate shown escaped."""
    return "".join(repr(c)[1:-1] if _unsafe(c) or not c.isprintable() and c != " " else c for c in text)


def short(text: Any, limit: int = 60) -> str:
    """At most ``limit`` characters of ``text`` on one line (an excerpt of an offending token)."""
    s = one_line(str(text))
    return s if len(s) <= limit else s[: limit - 3] + "..."


# --- TOML ----------------------------------------------------------------------
_TOML_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def toml_string(text: str) -> str:
    """A TOML basic string (with its quotes) that reads back as ``text``.

    Raises:
        ValueError: ``text`` holds a lone surrogate (not Unicode text: not representable in TOML).
    """
    out = []
    for c in text:
        if c in _TOML_ESCAPES:
            out.append(_TOML_ESCAPES[c])
        elif unicodedata.category(c) == "Cs":
            raise ValueError(f"not Unicode text (lone surrogate {ord(c):#x})")
        elif _unsafe(c) or c == "\x7f":
            out.append(_u(c))
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def toml_comment(text: str) -> str:
    r"""``text`` for a TOML comment: one line, no control character (escaped as ``\\uXXXX``)."""
    return "".join(_u(c) if _unsafe(c) or c == "\x7f" else c for c in text)


# --- HTML and JavaScript ----------------------------------------------------------
_SCRIPT_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def script_json(data: Any) -> str:
    """JSON of ``data`` safe inside ``<script>``: no ``<``, ``>``, ``&`` or line separators appear raw.

    So neither ``</script>`` nor ``<!--`` (which would switch the HTML parser
    into its escaped script state) can end or swallow the element; ``JSON.parse``
    of the text gives ``data`` back.
    """
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
    return "".join(_SCRIPT_ESCAPES.get(c, c) for c in text)


def html_text(text: str) -> str:
    """``text`` for HTML element content or a quoted attribute (``&<>"'`` and controls as references)."""
    out = []
    for c in text:
        if c in "&<>\"'":
            out.append(f"&#{ord(c)};")
        elif _unsafe(c) and c not in "\t\n":
            out.append(_u(c))  # not allowed raw in HTML; shown as text
        else:
            out.append(c)
    return "".join(out)


# --- XML -------------------------------------------------------------------------
def _xml_char_ok(c: str) -> bool:
    o = ord(c)
    return o in (0x9, 0xA, 0xD) or 0x20 <= o <= 0xD7FF or 0xE000 <= o <= 0xFFFD or 0x10000 <= o <= 0x10FFFF


def xml_attr(text: str) -> str:
    r"""A quoted XML 1.0 attribute value; characters XML cannot hold at all are written as ``\\uXXXX`` text."""
    out = []
    for c in text:
        if not _xml_char_ok(c):
            out.append(_u(c))
        elif c in '&<>"':
            out.append({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}[c])
        elif c in "\t\n\r":
            out.append(f"&#{ord(c)};")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def xml_comment(text: str) -> str:
    """``text`` for an XML comment: one line, no ``--``, no character XML cannot hold."""
    clean = "".join(c if _xml_char_ok(c) and c not in "\n\r" else _u(c) for c in text)
    while "--" in clean:
        clean = clean.replace("--", "- -")
    return clean + " " if clean.endswith("-") else clean


# --- figures, CSV ----------------------------------------------------------------
#: longest text from an input drawn in a figure [characters] (Matplotlib's layout of a longer title takes seconds)
FIGURE_TEXT = 300


def figure_text(text: str, limit: int = FIGURE_TEXT) -> str:
    """``text`` for a Matplotlib title or label, shown literally, one line, at most ``limit`` characters.

    Every ``$`` is escaped (no mathtext from an input); a longer text is cut, ending in ``...``.
    """
    return short(text, limit).replace("$", r"\$")


def csv_header(text: str) -> str:
    """A CSV header cell on one line (controls escaped); the csv module quotes commas and quotes."""
    return one_line(text)
