"""Text from files (scene names, object names, labeler names) made safe for viser's markdown,
which it renders as HTML (no viser)."""

from __future__ import annotations

import html
import re

_MARKDOWN_SPECIALS = re.compile(r"([\\`*_{}\[\]()#+\-.!|~>])")


def md_text(text: object) -> str:
    """``text`` shown literally in markdown: HTML escaped, markdown punctuation backslashed."""
    escaped = html.escape(str(text), quote=True)
    return _MARKDOWN_SPECIALS.sub(r"\\\1", escaped)
