"""The report as one self-contained HTML page: its Markdown rendered, figures inline as base64
PNG, images and tables held to the width of the viewer (MLflow's artifact viewer shows HTML in a
frame; a browser opens the file alone)."""

from __future__ import annotations

import html

PAGE_STYLE = """
body { font-family: system-ui, sans-serif; font-size: 14px; line-height: 1.45; margin: 1em;
       max-width: 900px; color: #1f2328; }
img { max-width: 100%; height: auto; display: block; margin: 0.5em 0; }
table { border-collapse: collapse; display: block; max-width: 100%; overflow-x: auto;
        margin: 0.5em 0; }
th, td { border: 1px solid #d0d7de; padding: 2px 6px; text-align: right; white-space: nowrap; }
th:first-child, td:first-child { text-align: left; }
code { font-size: 90%; }
"""


def render_html(markdown_text: str, title: str) -> str:
    """`markdown_text` (CommonMark with tables; raw HTML in it is escaped, not passed through)
    as a standalone HTML page titled `title`."""
    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark", {"html": False}).enable("table").render(markdown_text)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{PAGE_STYLE}</style>\n</head>\n"
        f"<body>\n{body}</body>\n</html>\n"
    )
