"""A small document model (headings, paragraphs, tables, figures) and its HTML and Markdown renderings.

The report is built once as a list of blocks; :func:`render_html` and :func:`render_markdown`
turn the same blocks into ``report.html`` (self-contained: inline CSS, PNG figures embedded
as data URIs, links to the SVG and PNG files) and ``report.md`` (figures referenced by
relative path). Text is plain and escaped by the renderers.
"""

from __future__ import annotations

import base64
import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path


def format_number(value) -> str:
    """A number as shown in the report's tables: four significant digits.

    Examples
    --------
    >>> format_number(0.14557962909), format_number(1.2e-05), format_number(215.0), format_number(float("nan"))
    ('0.1456', '1.2e-05', '215', 'nan')
    """
    value = float(value)
    return "nan" if math.isnan(value) else f"{value:.4g}"


@dataclass(frozen=True)
class Cell:
    """A table cell: its text, and for numbers the exact value and a key naming it.

    In HTML the value and key become ``data-value`` (``repr`` of the float, exact) and
    ``data-key`` attributes, so the numbers can be read back from the page unrounded. A cell
    with ``href`` links its text there (a path relative to the report's folder).
    """

    text: str
    value: float | None = None
    key: str | None = None
    css_class: str | None = None
    href: str | None = None

    @classmethod
    def number(cls, value, key=None):
        """A numeric cell showing :func:`format_number` of ``value``."""
        return cls(format_number(value), float(value), key)


@dataclass(frozen=True)
class Table:
    """A table with a caption; ``rows`` are lists of :class:`Cell` as long as ``header``."""

    anchor: str
    caption: str
    header: list
    rows: list


@dataclass(frozen=True)
class Heading:
    level: int
    text: str
    anchor: str | None = None


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Links:
    """A bullet list of ``(text, href)``; an ``href`` of ``None`` gives plain text."""

    items: list


@dataclass(frozen=True)
class Preformatted:
    """Preformatted text (e.g. JSON) under a summary line, collapsed unless ``expanded``.

    HTML: a ``<details>`` element (open when ``expanded``); Markdown: the same element around a
    fenced block, which GitHub, GitLab and Pandoc render collapsed too.
    """

    summary: str
    text: str
    language: str = ""
    expanded: bool = False


@dataclass(frozen=True)
class FigureBlock:
    """A figure written to ``png`` and ``svg`` (paths relative to the report's folder)."""

    anchor: str
    number: int
    caption: str
    png: Path
    svg: Path
    thesis: str | None = None
    notes: list = field(default_factory=list)

    @property
    def label(self) -> str:
        """``"Figure 3 (thesis Fig. 4.11)"``, or ``"Figure 4 (thesis Figs. 4.10, 4.13)"``."""
        thesis = f" (thesis Fig{'s' if ',' in self.thesis else ''}. {self.thesis})" if self.thesis else ""
        return f"Figure {self.number}{thesis}"


CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2em auto; max-width: 1200px;
       padding: 0 1em; line-height: 1.45; color: #222; }
h1, h2, h3 { line-height: 1.2; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
table { border-collapse: collapse; margin: .8em 0 1.4em; font-size: .9em; }
caption { text-align: left; font-weight: 600; padding-bottom: .3em; }
th, td { border: 1px solid #ccc; padding: .25em .5em; vertical-align: top; }
th { background: #f3f3f3; } td[data-value] { text-align: right; font-variant-numeric: tabular-nums; }
td.reproduced { background: #e3f4e1; } td.exceeded { background: #d6ecfa; }
td.not-reproduced { background: #f9dede; } summary { cursor: pointer; font-weight: 600; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .92em; } pre { background: #f7f7f7; padding: .8em; overflow-x: auto; font-size: .85em; }
"""


def _html_table(table: Table) -> str:
    lines = [f'<table id="{html.escape(table.anchor)}">', f"<caption>{html.escape(table.caption)}</caption>",
             "<thead><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in table.header) + "</tr></thead>",
             "<tbody>"]
    for row in table.rows:
        cells = []
        for cell in row:
            attributes = ""
            if cell.css_class:
                attributes += f' class="{html.escape(cell.css_class)}"'
            if cell.key is not None:
                attributes += f' data-key="{html.escape(cell.key)}"'
            if cell.value is not None:
                attributes += f' data-value="{cell.value!r}"'
            text = html.escape(cell.text)
            if cell.href:
                text = f'<a href="{html.escape(cell.href)}">{text}</a>'
            cells.append(f"<td{attributes}>{text}</td>")
        lines.append("<tr>" + "".join(cells) + "</tr>")
    lines.append("</tbody></table>")
    return "\n".join(lines)


def _html_figure(figure: FigureBlock, root: Path) -> str:
    data = base64.b64encode((root / figure.png).read_bytes()).decode("ascii")
    png, svg = figure.png.as_posix(), figure.svg.as_posix()
    notes = "".join(f"<br>{html.escape(note)}" for note in figure.notes)
    return (
        f'<figure id="{html.escape(figure.anchor)}">'
        f'<img src="data:image/png;base64,{data}" alt="{html.escape(figure.label + ": " + figure.caption)}">'
        f"<figcaption><b>{html.escape(figure.label)}.</b> {html.escape(figure.caption)}{notes}<br>"
        f'Files: <a href="{html.escape(svg)}">SVG</a> · <a href="{html.escape(png)}">PNG</a></figcaption></figure>'
    )


def render_html(blocks, root, title: str) -> str:
    """The blocks as one self-contained HTML page; PNG files are read from ``root`` and embedded."""
    root = Path(root)
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>{html.escape(title)}</title>", f"<style>{CSS}</style>", "</head>", "<body>",
             f"<h1>{html.escape(title)}</h1>"]
    for block in blocks:
        if isinstance(block, Heading):
            anchor = f' id="{html.escape(block.anchor)}"' if block.anchor else ""
            parts.append(f"<h{block.level}{anchor}>{html.escape(block.text)}</h{block.level}>")
        elif isinstance(block, Paragraph):
            parts.append(f"<p>{html.escape(block.text)}</p>")
        elif isinstance(block, Links):
            items = "".join(
                f'<li><a href="{html.escape(href)}">{html.escape(text)}</a></li>' if href else
                f"<li>{html.escape(text)}</li>" for text, href in block.items)
            parts.append(f"<ul>{items}</ul>")
        elif isinstance(block, Table):
            parts.append(_html_table(block))
        elif isinstance(block, Preformatted):
            parts.append(f"<details{' open' if block.expanded else ''}><summary>{html.escape(block.summary)}</summary>"
                         f"<pre>{html.escape(block.text)}</pre></details>")
        elif isinstance(block, FigureBlock):
            parts.append(_html_figure(block, root))
        else:
            raise TypeError(f"unknown report block {type(block).__name__}")
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def _markdown_text(text: str) -> str:
    return str(text).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def _markdown_cell(cell: Cell) -> str:
    text = _markdown_text(cell.text)
    return f"[{text}]({cell.href})" if cell.href else text


def heading_slug(text: str) -> str:
    """The anchor Markdown renderers (GitHub, GitLab, Pandoc's gfm) give a heading.

    Examples
    --------
    >>> heading_slug("Scenario thesis-case3 (balanced)")
    'scenario-thesis-case3-balanced'
    """
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def render_markdown(blocks, title: str) -> str:
    """The blocks as Markdown; figures are images referenced by their relative PNG paths.

    Links to a heading's anchor (``#claims``) become links to the heading's Markdown slug.
    """
    slugs = {f"#{b.anchor}": f"#{heading_slug(b.text)}" for b in blocks if isinstance(b, Heading) and b.anchor}
    parts = [f"# {title}", ""]
    for block in blocks:
        if isinstance(block, Heading):
            parts += [f"{'#' * block.level} {block.text}", ""]
        elif isinstance(block, Paragraph):
            parts += [block.text, ""]
        elif isinstance(block, Links):
            parts += [f"* [{text}]({slugs.get(href, href)})" if href else f"* {text}"
                      for text, href in block.items] + [""]
        elif isinstance(block, Table):
            parts += [f"**{block.caption}**", "",
                      "| " + " | ".join(_markdown_text(h) for h in block.header) + " |",
                      "|" + "---|" * len(block.header)]
            parts += ["| " + " | ".join(_markdown_cell(cell) for cell in row) + " |" for row in block.rows]
            parts.append("")
        elif isinstance(block, Preformatted):
            parts += [f"<details{' open' if block.expanded else ''}><summary>{html.escape(block.summary)}</summary>",
                      "", f"```{block.language}", block.text, "```", "", "</details>", ""]
        elif isinstance(block, FigureBlock):
            notes = "".join(f" {note}" for note in block.notes)
            parts += [f"![{block.label}]({block.png.as_posix()})", "",
                      f"*{block.label}.* {block.caption}{notes} ([SVG]({block.svg.as_posix()}))", ""]
        else:
            raise TypeError(f"unknown report block {type(block).__name__}")
    return "\n".join(parts)
