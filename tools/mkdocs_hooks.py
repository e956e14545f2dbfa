"""MkDocs hooks (mkdocs.yml ``hooks:``): render the pages as GitHub renders them.

The pages are also read on GitHub, where a list or a code fence may follow a paragraph line directly.
Python-Markdown needs a blank line there, and without one it runs the list into the paragraph. This hook
adds that blank line at build time, outside code fences, so no page has to be written for one renderer.
"""

from __future__ import annotations

import re

_ITEM = re.compile(r"^(?:[-*+]|\d+\.) ")
_FENCE = re.compile(r"^\s*(```|~~~)")


def _is_text(line: str) -> bool:
    """A paragraph line: not blank, not indented, not a list item, heading, table row, quote, fence or HTML."""
    return bool(line.strip()) and not line[0].isspace() and not _ITEM.match(line) and line[0] not in "#|>!<?`~"


def blank_lines_before_blocks(markdown: str) -> str:
    """The page with a blank line between a paragraph line and a list or code fence that follows it."""
    out: list[str] = []
    fence = None
    for line in markdown.split("\n"):
        opens = _FENCE.match(line)
        if fence is None and (opens or _ITEM.match(line)) and out and _is_text(out[-1]):
            out.append("")
        if opens:
            fence = None if fence == opens.group(1) else fence or opens.group(1)
        out.append(line)
    return "\n".join(out)


def on_page_markdown(markdown: str, **kwargs) -> str:
    return blank_lines_before_blocks(markdown)
