"""The shipped example scripts run headless and say what they claim."""

from __future__ import annotations

import importlib.util

import numpy as np
from conftest import ROOT


def load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_reproduce_paper_runs_and_certifies(capsys):
    rows = load("reproduce_paper").main(["--starts", "2"])
    out = capsys.readouterr().out
    assert "| scalar |" in out and "Why the numbers differ" in out
    assert len(rows) == 5 and all(r["certified"] for r in rows)
    # The printed values are near, not at, the exact equilibria (spec §7).
    for r in rows:
        assert np.max(np.abs(np.subtract(r["exact"], r["printed"]))) < 0.05
