"""Text from files (session bytes, file and rater names) made safe to show in Markdown.

Every text the report quotes from a file it did not write -- a session file's bytes in a refusal message, a
session file's name, a rater's name -- goes through :func:`markdown_text` before it is put into Markdown that
a notebook displays (and nbconvert turns into a page) or into a table file. HTML pieces of the index page
escape with :func:`markupsafe.escape` instead (:mod:`sarl_lib.report.html`).
"""

from __future__ import annotations

import re
from typing import Any

from markupsafe import escape

#: Markdown syntax a quoted text must not form: links and images (``[``, ``]``), code spans, emphasis, table
#: cells and backslash escapes, written as character references (shown as the character, never parsed).
_MARKDOWN = str.maketrans(
    {"[": "&#91;", "]": "&#93;", "`": "&#96;", "*": "&#42;", "|": "&#124;", "\\": "&#92;"}
)


def markdown_text(text: Any) -> str:
    """``text`` as Markdown that shows that text and forms no markup.

    HTML-escaped (``<``, ``>``, ``&``, quotes), Markdown's link, image, URL, code, emphasis, table and
    escape syntax written as character references, line breaks as spaces. A name of letters, digits,
    ``_``, ``.`` and ``-`` (every valid session name) is returned unchanged: an underscore is kept (at worst
    emphasis, never markup that runs or links)."""
    out = re.sub(r"\s*[\r\n]+\s*", " ", str(escape(str(text)))).translate(_MARKDOWN)
    return out.replace("://", "&#58;//")  # a bare URL would become a link
