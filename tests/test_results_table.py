"""The headline figures are written once, in docs/results.yaml: the README's results table and
the summary atop docs/results.md must be what `scripts/results_table.py` generates from it."""

from __future__ import annotations

import pytest
import yaml

from scripts.results_table import SOURCE, TARGETS, expected, main, render


@pytest.mark.parametrize("path", list(TARGETS), ids=lambda p: p.name)
def test_the_results_tables_are_generated_from_the_one_source(path):
    assert path.read_text() == expected(path, TARGETS[path]), (
        f"{path.name}: its results table differs from docs/results.yaml (python scripts/results_table.py --write)"
    )


def test_a_figure_changed_in_one_place_only_is_caught(tmp_path, monkeypatch):
    figure = yaml.safe_load(SOURCE.read_text())["rows"][0]["held-out score"]  # whatever it is now
    readme = tmp_path / "README.md"
    readme.write_text(next(iter(TARGETS)).read_text().replace(figure, "0.999 of 1"))
    monkeypatch.setattr("scripts.results_table.TARGETS", {readme: ""})
    assert main([]) == 1
    assert main(["--write"]) == 0 and figure in readme.read_text() and main([]) == 0


def test_a_row_without_a_column_is_refused(tmp_path):
    source = tmp_path / "results.yaml"
    source.write_text(SOURCE.read_text().replace('    paper: "0.90"\n', "", 1))
    with pytest.raises(ValueError, match=r"block push \(state\).*\['paper'\]"):
        render(source)
