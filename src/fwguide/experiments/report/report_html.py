"""A self-contained HTML report: sections of prose, tables and inline PNG figures (base64), one
file with no external resource."""

from __future__ import annotations

import base64
import html
import io
import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.figure import Figure

VERDICT_COLOURS = {"confirmed": "#1a7f37", "partly": "#9a6700", "refuted": "#cf222e"}

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1000px; margin: 2em auto; padding: 0 1em; color: #1f2328; }
h1 { border-bottom: 2px solid #d0d7de; } h2 { margin-top: 2em; border-bottom: 1px solid #d0d7de; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
td, th { border: 1px solid #d0d7de; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f6f8fa; } .verdict { font-weight: bold; } img { max-width: 100%; }
code, pre { background: #f6f8fa; padding: 0.1em 0.3em; } pre { padding: 0.6em; overflow-x: auto; font-size: 0.8em; }
"""


@dataclass
class Section:
    title: str
    parts: list[str] = field(default_factory=list)

    def text(self, paragraph: str) -> None:
        self.parts.append(f"<p>{html.escape(paragraph)}</p>")

    def table(self, headers: list[str], rows: list[list]) -> None:
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in headers)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(format_short(v))}</td>" for v in row) + "</tr>" for row in rows)
        self.parts.append(f"<table><tr>{head}</tr>{body}</table>")

    def figure(self, fig: Figure, caption: str, anchor: str) -> None:
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=100)
        encoded = base64.b64encode(buffer.getvalue()).decode("ascii")
        self.parts.append(f'<figure id="{anchor}"><img alt="{html.escape(caption)}" '
                          f'src="data:image/png;base64,{encoded}"><figcaption>{html.escape(caption)}</figcaption></figure>')

    def claims(self, claims: list[dict]) -> None:
        rows = []
        for claim in claims:
            colour = VERDICT_COLOURS.get(claim["verdict"], "#1f2328")
            figure = claim.get("figure")
            link = f'<p><a href="#{html.escape(str(figure))}">its figure</a></p>' if figure else ""
            rows.append(f"<tr><td>{claim['id']}</td><td>{html.escape(claim['statement'])}</td>"
                        f'<td class="verdict" style="color:{colour}">{claim["verdict"]}</td>'
                        f"<td>{evidence_table(claim.get('evidence'))}{link}</td></tr>")
        self.parts.append("<table><tr><th>claim</th><th>statement</th><th>verdict</th><th>evidence</th></tr>"
                          + "".join(rows) + "</table>")


def evidence_rows(evidence: object, prefix: str = "") -> list[tuple[str, str]]:
    """(name, value) pairs of a claim's evidence: nested tables flattened to dotted names, a list
    of numbers summarised (its values when few, else count, min and max)."""
    if isinstance(evidence, dict):
        rows = []
        for key, value in evidence.items():
            rows += evidence_rows(value, f"{prefix}.{key}" if prefix else str(key))
        return rows
    if isinstance(evidence, (list, tuple)):
        numbers = [v for v in evidence if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if evidence and len(numbers) == len(evidence):
            if len(numbers) <= 6:
                return [(prefix, ", ".join(format_short(float(v)) for v in numbers))]
            return [(prefix, f"{len(numbers)} values, {format_short(float(min(numbers)))} … "
                             f"{format_short(float(max(numbers)))}")]
        if all(isinstance(v, dict) for v in evidence) and len(evidence) <= 12:
            rows = []
            for index, value in enumerate(evidence):
                rows += evidence_rows(value, f"{prefix}[{index}]")
            return rows
        return [(prefix, json.dumps(evidence, default=str)[:200])]
    return [(prefix or "value", format_short(float(evidence)) if isinstance(evidence, float) else str(evidence))]


def evidence_table(evidence: object) -> str:
    """A claim's evidence as a table of named values (at most 40 rows, then a count)."""
    if evidence is None:
        return ""
    rows = evidence_rows(evidence)
    shown = "".join(f"<tr><td>{html.escape(name)}</td><td>{html.escape(value)}</td></tr>" for name, value in rows[:40])
    more = f"<tr><td colspan=2>… {len(rows) - 40} more in claims.json</td></tr>" if len(rows) > 40 else ""
    return f"<table class=\"evidence\"><tr><th>evidence</th><th>value</th></tr>{shown}{more}</table>"


def format_short(value: object) -> str:
    """A table cell: "–" for missing, 4 significant digits for floats (the CLI's tables too)."""
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def render(title: str, intro: str, sections: list[Section]) -> str:
    toc = "".join(f'<li><a href="#s{i}">{html.escape(s.title)}</a></li>' for i, s in enumerate(sections))
    body = "".join(f'<h2 id="s{i}">{html.escape(s.title)}</h2>' + "".join(s.parts) for i, s in enumerate(sections))
    return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1><p>{html.escape(intro)}</p>"
            f"<ul>{toc}</ul>{body}</body></html>\n")
