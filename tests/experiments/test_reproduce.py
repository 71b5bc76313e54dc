"""fwguide reproduce --quick: every claim judged with evidence, a self-contained report, resumable."""

from __future__ import annotations

import json
from html.parser import HTMLParser

from typer.testing import CliRunner

from fwguide.cli import app

from reference_metrics import REFERENCE, plain, compare

# Our verdicts (docs/tracking.md, docs/paths.md, docs/geolocation.md and README give the evidence).
EXPECTED = {"C1": "confirmed", "C2": "confirmed", "C3": "confirmed", "C4": "confirmed", "C5": "partly",
            "C6": "confirmed", "C7": "partly", "C8": "refuted", "C9": "partly", "C10": "partly",
            "C11": "confirmed", "C12": "partly"}


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.sources, self.headings, self._in_h2 = [], [], False

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.sources.append(dict(attrs)["src"])
        self._in_h2 = tag == "h2"

    def handle_data(self, data):
        if self._in_h2:
            self.headings.append(data)
            self._in_h2 = False


def test_quick_reproduce_judges_every_claim_and_resumes(tmp_path):
    out = tmp_path / "report"
    result = CliRunner().invoke(app, ["reproduce", "--quick", "--out", str(out)])
    assert result.exit_code == 0, result.output
    claims = json.loads((out / "claims.json").read_text())
    assert [c["id"] for c in claims] == [f"C{i}" for i in range(1, 13)]
    for claim in claims:
        assert set(claim) >= {"id", "statement", "verdict", "evidence", "figure"}
        assert claim["statement"] and claim["evidence"]
    assert {c["id"]: c["verdict"] for c in claims} == EXPECTED
    # Issue 17's reference: every claim's evidence as recorded before the restructuring.
    reference = json.loads(REFERENCE.read_text(encoding="utf-8"))["reproduce_quick"]
    assert compare(reference, {c["id"]: plain({"verdict": c["verdict"], "evidence": c["evidence"]}) for c in claims},
                   "reproduce") == []
    page = _Images()
    page.feed((out / "report.html").read_text())
    assert len(page.sources) >= 7 and all(src.startswith("data:image/png;base64,") for src in page.sources)
    # Every chapter has its figure (issue 19), and evidence is a table, not a JSON dump.
    text = (out / "report.html").read_text()
    chapters = text.split("<h2 ")[2:]  # after the verdicts
    assert len(chapters) == 7 and all("<figure" in chapter for chapter in chapters)
    assert "<pre>" not in text and text.count('class="evidence"') >= 12
    assert any("Chapter 2" in h for h in page.headings) and any("Chapter 3" in h for h in page.headings)
    assert "http://" not in (out / "report.html").read_text() and "https://" not in (out / "report.html").read_text()
    # An interrupted run resumes: finished steps are kept (here: all of them, nothing recomputed).
    steps = sorted((out / "steps").glob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in steps]
    again = CliRunner().invoke(app, ["reproduce", "--quick", "--out", str(out)])
    assert again.exit_code == 0, again.output
    assert [p.stat().st_mtime_ns for p in steps] == stamps
    assert json.loads((out / "claims.json").read_text()) == claims
