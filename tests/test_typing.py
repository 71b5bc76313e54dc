"""The package ships `py.typed`: its annotations are a public contract, so mypy holds it to them.

The configuration ([tool.mypy] in pyproject.toml) refuses untyped or partly typed definitions, so a
new public function without annotations fails here, not in a user's type checker.
"""
from __future__ import annotations

from pathlib import Path

from mypy import api as mypy_api

REPO = Path(__file__).resolve().parents[1]


def test_package_type_checks_with_every_definition_annotated(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    stdout, stderr, status = mypy_api.run(
        ["--config-file", str(REPO / "pyproject.toml"), "--cache-dir", str(tmp_path / "cache")]
    )
    assert status == 0, stdout + stderr


def test_typing_marker_and_packaged_scenarios_are_shipped():
    import tomllib

    assert (REPO / "src" / "fwguide" / "py.typed").is_file()
    assert list((REPO / "src" / "fwguide" / "scenarios").glob("*.toml"))
    package_data = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert {"py.typed", "scenarios/*.toml"} <= set(package_data["fwguide"])
