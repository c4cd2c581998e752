"""MkDocs hook: pages that stand at the repository's root (README, CONTRIBUTING, CHANGELOG).

``docs/index.md``, ``docs/contributing.md`` and ``docs/changelog.md`` each hold one line,
``include: FILE``; this hook puts the file's text in its place, with the links that point
into ``docs/`` made relative to the site, and links to other files of the repository
(which the site does not carry) turned into code spans.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

_INCLUDE = re.compile(r"^include: (\S+)$")
_LINK = re.compile(r"(!?)\[([^\]]*)\]\(((?!https?://|#)[^)\s]+)\)")


def _relink(match: re.Match[str]) -> str:
    bang, text, target = match.groups()
    if target.startswith("docs/"):
        return f"{bang}[{text}]({target.removeprefix('docs/')})"
    return f"{text} (`{target}`)" if text != target else f"`{target}`"


def on_page_markdown(markdown: str, page: Any, config: Any, **_: Any) -> str:
    """Replace an ``include: FILE`` page by FILE's text, its links fitted to the site."""
    found = _INCLUDE.match(markdown.strip())
    if not found:
        return markdown
    root = Path(config["config_file_path"]).parent
    text = (root / found.group(1)).read_text(encoding="utf-8")
    return _LINK.sub(_relink, text)
