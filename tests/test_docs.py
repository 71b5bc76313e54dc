"""The docs name every scenario key of every law, on the law family's own page."""

from pathlib import Path

import pytest

from fwguide.guidance import LAWS

DOCS = Path(__file__).parent.parent / "docs" / "laws"
PAGES = {
    "smc-linear": "sliding-mode.md", "smc-mixed": "sliding-mode.md", "smc-arctan": "sliding-mode.md",
    "smc-dubins": "sliding-mode.md", "carrot": "geometric.md", "nlgl": "geometric.md", "plos": "geometric.md",
    "vector-field": "vector-field.md", "lqr": "lqr.md", "l1": "l1.md", "npfg": "npfg.md",
}


def test_every_law_has_a_page():
    assert set(PAGES) == set(LAWS)


@pytest.mark.parametrize("name", sorted(LAWS))
def test_page_documents_every_key(name):
    text = (DOCS / PAGES[name]).read_text(encoding="utf-8")
    assert f"`{name}`" in text
    for spec in LAWS[name].parameter_specs():
        assert f"`{spec.key}`" in text, (name, spec.key)
