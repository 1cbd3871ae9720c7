"""The end-to-end gap validation (highjump.validation.gap_rematch): a two-case version with a
capped matching budget checks the pipeline (recordings written, every trial matched, the
joint attribution run, rows kept and skipped on a rerun); the measured quick-budget results
are in docs/results/quick/gap_rematch/gap_rematch.md."""

import json

from highjump.validation import gap_rematch as gr

CASES = ({"truth": [], "magnitudes": {}, "seed": 11},
         {"truth": ["biarticular_coupling"], "magnitudes": {"biarticular_coupling": 0.5},
          "seed": 12})


def test_two_cases_end_to_end_and_a_rerun_skips_them(tmp_path, monkeypatch):
    out = gr.validate_rematch(tmp_path, cases=CASES, evaluations=300, trials=("main", "fast"),
                              floor_draws=6, null_draws=4)
    assert [r["truth"] for r in out["rows"]] == [c["truth"] for c in CASES]
    for k, row in enumerate(out["rows"]):
        case = tmp_path / "cases" / f"case-{k:02d}"
        for trial in ("main", "fast"):
            summary = json.loads((case / f"match_{trial}" / "summary.json").read_text())
            assert summary["evaluations"] == 300 and summary["effects"] == {}
            assert (case / "recording" / f"trial_{trial}.csv").exists()
        assert len(row["match_scores_pct"]) == 2 and row["gap_null"] <= row["gap_before"]
    assert out["rows"][0]["visibility"] == 0.0 and out["rows"][1]["visibility"] > 0.0
    assert "| none |" in (tmp_path / "gap_rematch.md").read_text()

    def no_more_work(*_, **__):
        raise AssertionError("a finished case was run again")

    monkeypatch.setattr(gr, "synthesize_withheld", no_more_work)
    again = gr.validate_rematch(tmp_path, cases=CASES, evaluations=300,
                                trials=("main", "fast"), floor_draws=6, null_draws=4)
    assert again["rows"] == out["rows"]
