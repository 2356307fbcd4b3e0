"""``report.md`` as a self-contained HTML page (``summary.html``), the page that shows the
summary and the claims table inside ``snakemake --report`` (registered with ``report()`` by
the rule ``report``)."""

from __future__ import annotations

import html

import markdown

#: Inline style of the page: readable tables (the claims table is wide: it scrolls sideways).
STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; font-size: 14px;
       line-height: 1.45; margin: 1.5em auto; max-width: 80em; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.3em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 12.5px; display: block;
        overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: 3px 6px; text-align: left; vertical-align: top; }
th { background: #f2f2f2; } tr:nth-child(even) td { background: #fafafa; }
code { background: #f4f4f4; padding: 0 2px; }
"""


def markdown_page(md: str, title: str) -> str:
    """A complete HTML document (UTF-8, inline style, no external resources) of the markdown
    text ``md`` (headings, paragraphs, lists, emphasis, code and pipe tables), titled
    ``title``. Raw HTML in ``md`` is shown as text, so ``<beta>`` stays ``<beta>``."""
    conv = markdown.Markdown(extensions=["tables", "sane_lists"], output_format="html")
    conv.preprocessors.deregister("html_block")  # text in angle brackets is text, not tags
    conv.inlinePatterns.deregister("html")
    body = conv.convert(md)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n"
        f"<body>\n{body}\n</body>\n</html>\n"
    )
