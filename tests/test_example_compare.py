"""examples/compare_solvers.py runs headless, and its rows agree with the independent reference.

Its own file, so that the test runner's workers can share the examples' costliest tests.
"""

from __future__ import annotations

import json
import runpy

import pytest

from model import load_game
from tests.helpers import EXAMPLES
from tests.reference import reference_equilibrium

#: Exact-backend methods of the comparison that must land on the equilibrium.
EXACT_METHODS = ("mcp", "mcp-newton", "iterative", "exhaustive", "scipy-br")
AGREE_ATOL = 1e-6


@pytest.mark.slow
def test_compare_example_runs_headless(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ns = runpy.run_path(str(EXAMPLES / "compare_solvers.py"), run_name="compare_solvers")
    plot, data = tmp_path / "compare.png", tmp_path / "compare.json"
    results = ns["main"]([str(plot), "--quick", "--json", str(data)])
    out = capsys.readouterr().out
    assert len(results) == 2 and all(r.reference.certified for r in results)
    assert "examples/scalar.toml" in out and "examples/pursuit_evasion.toml" in out
    assert f"plot written to {plot}" in out and plot.stat().st_size > 0
    # The data table keeps the text table's note marks, and the notes they refer to come with it.
    tables = json.loads(data.read_text(encoding="utf-8"))["tables"]
    for res, table in zip(results, tables.values()):
        assert table["columns"][-1] == "note" and table["notes"][-1] == ns["CERTIFIED_NOTE"]
        marks = [row[-1] for row in table["rows"]]
        assert marks == res.note_marks()[0] and any(marks)
        assert all(any(note.startswith(f"{m} ") for note in table["notes"]) for m in marks if m)
    for res, file in zip(results, ("scalar.toml", "pursuit_evasion.toml")):
        want = reference_equilibrium(load_game(EXAMPLES / file))
        for method in EXACT_METHODS:
            r = res.row(method)
            assert max(abs(r.p - want[0]), abs(r.q - want[1])) <= AGREE_ATOL, method
