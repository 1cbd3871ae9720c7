"""`highjump gap-validate`: the attribution checked on recordings whose effects are withheld.

Linearised validation at one matched model: each case is a recording made by the matched
model's own activations plus withheld effects (none, one at two magnitudes, or two), with
digitising noise of its own seed; the attribution (highjump.diagnosis.which) sees only the
recording. A calibration set sets the threshold factor; a separate test set is scored. Not
yet the full validation: there the model would be re-matched to each case first.

Detectability is measured, not declared: a case counts as showable when its true effects'
signature, beyond what activations and stiffness factors can mimic, is at least
`SHOWABLE_VISIBILITY` noise units long.
"""

from __future__ import annotations

import contextlib
import math
import tempfile

import numpy as np

from highjump.diagnosis import which
from highjump.distribute import SweepFailed, Task, run_sweep

SHOWABLE_VISIBILITY = 4.0
FACTORS = (1.5, 2.0, 3.0)  # threshold factors the calibration set chooses from


# magnitudes of each candidate's effect: the test set two per candidate, calibration others
_LEVELS = {"low": {"test": (0.0, 0.15), "calibration": (0.1,)},
           "high": {"test": (1.0, 0.85), "calibration": (0.9,)},
           "on": {"test": (0.5, 1.0), "calibration": (0.75,)}}


def cases(seed0: int, kind: str) -> list[dict]:
    """Cases of one set: every candidate at its magnitudes, three no-effect, three
    two-effect (the test set: 36 cases)."""
    cands = which.candidates()
    rng = np.random.default_rng(seed0)
    out = [{"truth": [], "magnitudes": {}} for _ in range(3)]
    for name, mags in cands.items():
        effect = next(iter(mags))
        side = name.split(":")[1] if ":" in name else "on"
        for level in _LEVELS[side][kind]:
            out.append({"truth": [name], "magnitudes": {effect: level}})
    pairs = [("biarticular_coupling", "series_elasticity:low"),
             ("passive_limits", "force_length:low"),
             ("activation_dynamics", "wobbling_stiffness:low")]
    for a, b in pairs:
        mags = {**cands[a], **cands[b]}
        out.append({"truth": [a, b], "magnitudes": mags})
    for k, case in enumerate(out):
        case["seed"] = int(rng.integers(1 << 31)) + k
    return out


def case_residual(lin, case: dict) -> np.ndarray:
    """The case's recording (the matched model plus its effects, with its own noise) minus
    the matched simulation (every trial's, for a joint linearisation)."""
    return lin.case_residual(case["magnitudes"], case["seed"])


def attributed_row(lin, case: dict, residual: np.ndarray, thresholds: dict,
                   keep_gains: bool = False) -> dict:
    """The case's attribution as a row; `keep_gains` adds each candidate's gain, threshold
    and held-out gain (what rescoring with other thresholds needs)."""
    result = which.attribute(lin, residual, thresholds)
    # a true effect whose simulation fails at this match has no signature: no refit can name
    # it, and the case cannot show it (measured: biarticular coupling on an end-to-end match)
    unsimulable = [t for t in case["truth"] if t not in lin.signatures]
    truth_vec = sum((lin.signatures[t] for t in case["truth"] if t not in unsimulable),
                    np.zeros_like(lin.s0))
    visibility = float(np.linalg.norm(lin.project(truth_vec))) if case["truth"] else 0.0
    if unsimulable:
        visibility = 0.0
    ranked = [r["candidate"] for r in result["ranking"]]
    row = {**case, "attributed": result["attributed"], "top": ranked[:2],
           **({"truth_without_signature": unsimulable} if unsimulable else {}),
           "visibility": visibility, "showable": visibility >= SHOWABLE_VISIBILITY,
           "gap_before": result["gap_before_rms_floor"],
           "gap_null": result["gap_null_refit_rms_floor"],
           "gap_after": result["gap_after_rms_floor"],
           **gap_shares(result, case["truth"], len(residual))}
    if keep_gains:
        row["candidates"] = {r["candidate"]: {"gain": r["gain"], "threshold": r["threshold"],
                                              "heldout_gain": r["heldout_gain"]}
                             for r in result["ranking"]}
    return row


def gap_shares(result: dict, truth: list[str], n: int) -> dict:
    """The share of the gap beyond the null refit (|P r|^2) that the first attributed
    candidate removes, and that the true one removes (the larger of two true ones) on its own
    (its gain over |P r|^2; None without a pick or a truth)."""
    total = result["gap_null_refit_rms_floor"] ** 2 * n
    gain = {r["candidate"]: r["gain"] for r in result["ranking"]}
    chosen = result["attributed"][:1]
    true = [gain[t] for t in truth if t in gain]
    return {"gap_null_misfit": total,
            "gap_share_chosen": gain[chosen[0]] / total if chosen and total > 0 else None,
            "gap_share_true": max(true) / total if true and total > 0 else None}


def picked_share(row: dict, picked: list[str]) -> float | None:
    """gap_share_chosen of a row whose pick is `picked` (a rescored row; needs the row's
    candidates' gains)."""
    total = row.get("gap_null_misfit")
    if not picked or not total:
        return None
    return row["candidates"][picked[0]]["gain"] / total


def confusion(rows: list[dict]) -> dict[str, dict[str, int]]:
    """Counts of the first attributed effect (its name without the end: "-" for none) by
    the cases' true effects ("none", or the true effects joined with " + ")."""
    table: dict[str, dict[str, int]] = {}
    for r in rows:
        truth = " + ".join(sorted(map(_effect, r["truth"]))) or "none"
        picked = _effect(r["attributed"][0]) if r["attributed"] else "-"
        table.setdefault(truth, {})
        table[truth][picked] = table[truth].get(picked, 0) + 1
    return table


def run_case(lin, case: dict, thresholds: dict) -> dict:
    return attributed_row(lin, case, case_residual(lin, case), thresholds)


def case_rows(case: dict, threshold_sets: list[dict], linearisation: str, lin) -> dict:
    """One sweep task: the case's recording made once and attributed under each threshold
    set (`linearisation`, lin's fingerprint, only keys the stored result to it)."""
    r = case_residual(lin, case)
    return {"rows": [attributed_row(lin, case, r, th) for th in threshold_sets]}


def _sweep(lin, kind: str, set_cases: list[dict], threshold_sets: list[dict], client,
           cases_dir) -> list[list[dict]]:
    """Each case's rows (one per threshold set), the cases run as a sweep."""
    fp = lin.fingerprint()
    tasks = [Task(f"{kind}-{k:02d}", case_rows,
                  {"case": c, "threshold_sets": threshold_sets, "linearisation": fp})
             for k, c in enumerate(set_cases)]
    kept = cases_dir is not None
    with contextlib.ExitStack() as stack:
        if not kept:  # nothing to resume from: a scratch folder
            cases_dir = stack.enter_context(tempfile.TemporaryDirectory())
        out = run_sweep(tasks, cases_dir, client=client, shared={"lin": lin},
                        desc=f"gap validation, {kind} cases")
    if not out.ok:
        raise SweepFailed(f"{len(out.failed)} {kind} cases failed: "
                          + "; ".join(f"{k}: {v}" for k, v in out.failed.items())
                          + (f" (a rerun with the same {cases_dir} tries them again)"
                             if kept else ""))
    return [r["rows"] for r in out.results]


def _effect(name: str) -> str:
    return name.split(":")[0]


def score(rows: list[dict]) -> dict:
    none = [r for r in rows if not r["truth"]]
    showable = [r for r in rows if r["truth"] and r["showable"]]
    top1 = [r for r in showable if r["attributed"] and r["attributed"][0] in r["truth"]]
    top2 = [r for r in showable if set(r["top"]) & set(r["truth"])]
    wrong_effect = [r for r in rows if r["truth"] and r["attributed"]
                    and not set(map(_effect, r["attributed"])) & set(map(_effect, r["truth"]))]
    chosen = [r["gap_share_chosen"] for r in showable if r.get("gap_share_chosen") is not None]
    true = [r["gap_share_true"] for r in showable if r.get("gap_share_true") is not None]
    shares = bool(showable) and all("gap_share_chosen" in r for r in showable)  # rows before
    return {"cases": len(rows), "no_effect_cases": len(none), "showable_cases": len(showable),
            "top1_accuracy": len(top1) / len(showable) if showable else math.nan,
            "top2_accuracy": len(top2) / len(showable) if showable else math.nan,
            "false_alarm_rate": (sum(bool(r["attributed"]) for r in none) / len(none)
                                 if none else math.nan),
            "wrong_effect_rate": len(wrong_effect) / len(rows),
            "not_showable": sorted({t for r in rows if r["truth"] and not r["showable"]
                                    for t in r["truth"]}),
            # on the showable cases: the gap the pick closes (0 where nothing is picked)
            # against what the true effect closes
            "gap_closed_chosen_median": (float(np.median(
                [r["gap_share_chosen"] or 0.0 for r in showable])) if shares else math.nan),
            "gap_closed_true_median": float(np.median(true)) if true else math.nan,
            "gap_closed_chosen_when_picked_median": (float(np.median(chosen)) if chosen
                                                     else math.nan),
            "confusion": confusion(rows)}


def validate(lin, null_draws: int = 16, seed: int = 0, progress=print, client=None,
             cases_dir=None) -> dict:
    """Threshold factor chosen on the calibration set, the test set scored. The cases run as
    sweeps (highjump.distribute): in this process, or on the Dask `client`'s workers; with
    `cases_dir` each case's result is kept there and a rerun skips the cases done."""
    worst = which.null_gains(lin, null_draws, seed)
    sets = [which.thresholds_from(worst, f) for f in FACTORS]
    calibration = _sweep(lin, "calibration", cases(1000 + seed, "calibration"), sets, client,
                         cases_dir)
    best = None
    for k, (f, th) in enumerate(zip(FACTORS, sets, strict=True)):
        s = score([rows[k] for rows in calibration])
        key = (s["false_alarm_rate"] <= 0.1, s["top1_accuracy"] - s["wrong_effect_rate"])
        progress(f"calibration, threshold factor {f}: {s}")
        if best is None or key > best[0]:
            best = (key, f, th)
    _, factor, th = best
    rows = [r[0] for r in _sweep(lin, f"test-f{factor}", cases(2000 + seed, "test"), [th],
                                 client, cases_dir)]
    return {"threshold_factor": factor, "look_alikes": which.look_alikes(lin),
            "visibility": {n: float(np.linalg.norm(lin.project(d)))
                           for n, d in lin.signatures.items()},
            "test": score(rows), "rows": rows}
