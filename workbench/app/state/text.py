"""Text from outside (a file, a client, an error about either) made safe to show in the page.

viser renders ``add_markdown`` content as Markdown, raw HTML included, so a
CSV header cell like ``<iframe srcdoc="<script>…">`` pasted into a status
line would run script in the workbench page. Every string that did not
come from this program's own source — file names, header cells, error
messages that quote a file, anything a client sent — goes through
:func:`escape_markdown` before it is put into Markdown. One function, used
everywhere, so there is one place to get it right.
"""

from __future__ import annotations

import html
import re

#: Characters with a meaning in Markdown (CommonMark's ASCII punctuation that can start or end
#: markup); each is shown literally when preceded by a backslash.
_MARKDOWN_PUNCTUATION = re.compile(r"([\\`*_{}\[\]()#+\-!|~^$&])")
#: Control characters, including ESC of terminal colour codes and NUL.
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")
_ESCAPED = re.compile(r"\\(.)|&(?:lt|gt|quot|#39);")
_HTML = {"<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"}


def escape_markdown(text, max_chars: int = 300) -> str:
    """``text`` as inert Markdown: one line, at most ``max_chars`` characters, shown literally.

    Control characters (newlines, ESC, NUL) become spaces, so the result is
    one line; longer text is cut and ends with "…"; HTML metacharacters
    become entities and Markdown punctuation is backslash-escaped, so
    nothing in it can open a tag, a link, a table cell or emphasis.
    """
    text = _CONTROL.sub(" ", str(text))
    if len(text) > max_chars:
        text = text[:max(max_chars - 1, 0)] + "…"
    text = _MARKDOWN_PUNCTUATION.sub(r"\\\1", text)
    # After the backslashes, so the '&' and '#' of these entities stay markup.
    return "".join(_HTML.get(ch, ch) for ch in text)


def plain_text(markdown: str) -> str:
    """What :func:`escape_markdown` output reads as on the page (backslashes and entities undone)."""
    return _ESCAPED.sub(lambda m: m.group(1) if m.group(1) is not None else html.unescape(m.group(0)), markdown)
