"""A self-contained HTML report: sections of prose, tables and inline PNG figures (base64), one
file with no external resource."""

from __future__ import annotations

import base64
import html
import io
import json
from dataclasses import dataclass, field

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

    def figure(self, fig, caption: str, anchor: str) -> None:
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=100)
        encoded = base64.b64encode(buffer.getvalue()).decode("ascii")
        self.parts.append(f'<figure id="{anchor}"><img alt="{html.escape(caption)}" '
                          f'src="data:image/png;base64,{encoded}"><figcaption>{html.escape(caption)}</figcaption></figure>')

    def claims(self, claims: list[dict]) -> None:
        rows = []
        for claim in claims:
            colour = VERDICT_COLOURS.get(claim["verdict"], "#1f2328")
            evidence = html.escape(json.dumps(claim["evidence"], indent=1, default=str)[:3000])
            rows.append(f"<tr><td>{claim['id']}</td><td>{html.escape(claim['statement'])}</td>"
                        f'<td class="verdict" style="color:{colour}">{claim["verdict"]}</td>'
                        f"<td><details><summary>evidence</summary><pre>{evidence}</pre></details></td></tr>")
        self.parts.append("<table><tr><th>claim</th><th>statement</th><th>verdict</th><th>evidence</th></tr>"
                          + "".join(rows) + "</table>")


def format_short(value) -> str:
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
