"""The paper's Table I (IC, PE, ET per method and park kind, with success rate and SPL) and Table II (paired
Wilcoxon signed-rank tests of each method against ours), from trial records (one dict per finished trial, as the
trial runner writes them).

Conventions:
- a trial succeeds only when its status is "ok" and its "success" is true: crashed trials count as failed (SPL 0);
- means and standard deviations (sample, ddof=1; NaN below two trials) are over all trials of a group, crashed ones
  with their recorded values; PE only over trials whose "pe" is not null; compute time is the median over trials
  that report it;
- tests pair a method's trials with the reference's by (park_seed, task, trial) within a kind; a pair whose trial
  crashed in either method keeps its recorded IC and ET, and is left out of the PE test when either pe is null.
  Differences are method - reference: a positive IC shift means the method needed more interventions than ours.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from kiterunner.errors import ConfigError
from kiterunner.evaluation.statistics import paired_wilcoxon
from kiterunner.outputs import atomic_write_bytes

# The rows of the paper's Table I, in its order: the baselines, the two ablations, the full method.
PAPER_ROWS = ("vint", "gnm", "nomad", "lp-only", "gp-only", "kiterunner")
DISPLAY_NAMES = {"kiterunner": "Ours(LP+GP)", "lp-only": "Ours(LP)", "gp-only": "Ours(GP)", "gnm": "GNM",
                 "vint": "ViNT", "nomad": "NoMaD"}
# metric key of the tests -> (record field, label, unit, decimals)
METRICS = {"ic": ("interventions", "IC", "", 2), "pe": ("pe", "PE", "", 2),
           "et": ("execution_time_s", "ET", "s", 1)}
_NUMERIC = ("park_seed", "task", "trial", "interventions", "collisions", "execution_time_s", "spl")


def display_name(method: str) -> str:
    """The paper's name of a method ("kiterunner" -> "Ours(LP+GP)"); unknown names as given."""
    return DISPLAY_NAMES.get(method, method)


def kind_name(kind: str) -> str:
    return kind.capitalize()


def _check_record(r: dict, i: int) -> None:
    if not isinstance(r, dict):
        raise ConfigError(f"trial record {i} is not a mapping")
    missing = [k for k in ("method", "kind", "status", "success", "pe", "compute_ms_per_cycle", *_NUMERIC)
               if k not in r]
    if missing:
        raise ConfigError(f"trial record {i} lacks {missing}")
    for k in _NUMERIC:
        v = r[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"trial record {i} ({r['method']}, {r['kind']}): {k} must be a finite number, got {v!r}")
    for k in ("pe", "compute_ms_per_cycle"):
        v = r[k]
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
            raise ConfigError(f"trial record {i} ({r['method']}, {r['kind']}): {k} must be a number or null, "
                              f"got {v!r}")
    if r["status"] not in ("ok", "crashed"):
        raise ConfigError(f"trial record {i}: status must be 'ok' or 'crashed', got {r['status']!r}")


def succeeded(r: dict) -> bool:
    """Whether a trial counts as a success: it finished ("ok") and reached its goal."""
    return r["status"] == "ok" and bool(r["success"])


def _mean(v: Sequence[float]) -> float:
    return float(np.mean(v)) if len(v) else math.nan


def _std(v: Sequence[float]) -> float:
    return float(np.std(v, ddof=1)) if len(v) >= 2 else math.nan


def _interventions_by_cause(rs: list[dict]) -> dict[str, int]:
    """Interventions counted by cause: 'collision: <what was hit>' (records written before it was recorded:
    'collision: unknown'), 'off_route', 'no_progress'."""
    counts: dict[str, int] = {}
    for r in rs:
        for e in r.get("intervention_events", []):
            cause = f"collision: {e.get('with') or 'unknown'}" if e["kind"] == "collision" else e["kind"]
            counts[cause] = counts.get(cause, 0) + 1
    return dict(sorted(counts.items()))


def _group_stats(rs: list[dict]) -> dict:
    ic = [r["interventions"] for r in rs]
    pe = [r["pe"] for r in rs if r["pe"] is not None]
    et = [r["execution_time_s"] for r in rs]
    ms = [r["compute_ms_per_cycle"] for r in rs if r["compute_ms_per_cycle"] is not None]
    return {"trials": len(rs), "success_rate": _mean([float(succeeded(r)) for r in rs]),
            "ic_mean": _mean(ic), "ic_std": _std(ic), "pe_mean": _mean(pe), "pe_std": _std(pe), "pe_trials": len(pe),
            "et_mean": _mean(et), "et_std": _std(et),
            "spl_mean": _mean([float(r["spl"]) if succeeded(r) else 0.0 for r in rs]),
            "collisions_mean": _mean([r["collisions"] for r in rs]),
            "interventions_by_cause": _interventions_by_cause(rs),
            "compute_ms_median": float(np.median(ms)) if ms else math.nan,
            "crashed": sum(r["status"] == "crashed" for r in rs)}


def _paired_tests(method: dict, ref: dict, confidence: float) -> dict:
    """Wilcoxon tests of IC, PE, ET of a method's trials against the reference's (both keyed by pairing key)."""
    keys = sorted(set(method) & set(ref))
    out = {"pairs": len(keys)}
    for name, (field, _, _, _) in METRICS.items():
        pairs = [(method[k][field], ref[k][field]) for k in keys
                 if method[k][field] is not None and ref[k][field] is not None]
        out[name] = paired_wilcoxon(*zip(*pairs), confidence=confidence) if pairs else None
    return out


def summarise(records: Iterable[dict], reference: str = "kiterunner", confidence: float = 0.95) -> dict:
    """Per (kind, method) statistics and per kind the paired tests of every other method against `reference`.

    Returns {"reference", "confidence", "kinds", "methods", "groups": {kind: {method: stats}},
    "tests": {kind: {method: {"pairs", "ic", "pe", "et"}}}} where each test is paired_wilcoxon's dict (None when
    no pair has the metric). Records repeating (kind, method, park_seed, task, trial) are refused."""
    groups: dict[str, dict[str, dict[tuple, dict]]] = {}
    for i, r in enumerate(records):
        _check_record(r, i)
        key = (r["park_seed"], r["task"], r["trial"])
        trials = groups.setdefault(r["kind"], {}).setdefault(r["method"], {})
        if key in trials:
            raise ConfigError(f"trial record {i} repeats {r['method']} {r['kind']} park_seed/task/trial {key}")
        trials[key] = r
    kinds = sorted(groups)
    summary = {"reference": reference, "confidence": confidence, "kinds": kinds,
               "methods": sorted({m for k in kinds for m in groups[k]}), "groups": {}, "tests": {}}
    for kind in kinds:
        by_method = groups[kind]
        summary["groups"][kind] = {m: _group_stats(list(by_method[m].values())) for m in sorted(by_method)}
        summary["tests"][kind] = {m: _paired_tests(by_method[m], by_method[reference], confidence)
                                  for m in sorted(by_method) if m != reference and reference in by_method}
    return summary


def _order(summary: dict, methods_order: Sequence[str] | None) -> list[str]:
    """The methods to show: methods_order, or the reference first and the rest by name."""
    if methods_order is None:
        ref = summary["reference"]
        return ([ref] if ref in summary["methods"] else []) + [m for m in summary["methods"] if m != ref]
    return list(methods_order)


def _fmt(v: float, decimals: int) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:.{decimals}f}"


def _mean_std(g: dict, metric: str, decimals: int) -> str:
    mean, std = g[f"{metric}_mean"], g[f"{metric}_std"]
    if not math.isfinite(mean):
        return "–"
    return _fmt(mean, decimals) + (f" ± {_fmt(std, decimals)}" if math.isfinite(std) else "")


def format_p(p: float | None) -> str:
    """A p-value as the paper prints it: "<0.001" below 0.001, else 3 decimals."""
    if p is None or not math.isfinite(p):
        return "–"
    return "<0.001" if p < 0.001 else f"{p:.3f}"


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join([" --- "] * len(header)) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _csv(header: list[str], rows: list[list]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if isinstance(v, float) and math.isnan(v) else v for v in row])
    return buf.getvalue()


_T1_COLUMNS = (("ic", "IC"), ("pe", "PE"), ("et", "ET (s)"), ("success", "Success (%)"), ("spl", "SPL"))


def table1_markdown(summary: dict, methods_order: Sequence[str] | None = None) -> str:
    """Table I: a row per method; per kind IC, PE, ET (mean ± std), success rate (%) and SPL."""
    header = ["Method"] + [f"{kind_name(k)} {label}" for k in summary["kinds"] for _, label in _T1_COLUMNS]
    rows = []
    for m in _order(summary, methods_order):
        row = [display_name(m)]
        for k in summary["kinds"]:
            g = summary["groups"][k].get(m)
            if g is None:
                row += ["–"] * len(_T1_COLUMNS)
                continue
            row += [_mean_std(g, "ic", 2), _mean_std(g, "pe", 2), _mean_std(g, "et", 1),
                    _fmt(100.0 * g["success_rate"], 0), _fmt(g["spl_mean"], 2)]
        rows.append(row)
    return _markdown(header, rows)


_T1_CSV_FIELDS = ("trials", "ic_mean", "ic_std", "pe_mean", "pe_std", "et_mean", "et_std", "success_rate",
                  "spl_mean", "collisions_mean", "compute_ms_median", "crashed")


def table1_csv(summary: dict, methods_order: Sequence[str] | None = None) -> str:
    """Table I as CSV with unrounded numbers: method, name, then <kind>_<statistic> columns (empty = none)."""
    header = ["method", "name"] + [f"{k}_{f}" for k in summary["kinds"] for f in _T1_CSV_FIELDS]
    rows = []
    for m in _order(summary, methods_order):
        row = [m, display_name(m)]
        for k in summary["kinds"]:
            g = summary["groups"][k].get(m)
            row += [math.nan if g is None else g[f] for f in _T1_CSV_FIELDS]
        rows.append(row)
    return _csv(header, rows)


def _compared(summary: dict, methods_order: Sequence[str] | None) -> list[str]:
    tested = {m for k in summary["kinds"] for m in summary["tests"][k]}
    return [m for m in _order(summary, methods_order) if m in tested]


def table2_markdown(summary: dict, methods_order: Sequence[str] | None = None) -> str:
    """Table II: a row "<method> vs <reference>"; per kind and metric the p-value and the Hodges-Lehmann shift
    (method - reference) with its confidence interval."""
    ref, level = summary["reference"], f"{100 * summary['confidence']:g}%"
    header = ["Comparison"]
    for k in summary["kinds"]:
        for _, label, _, _ in METRICS.values():
            header += [f"{kind_name(k)} {label} p", f"{kind_name(k)} {label} Δ [{level} CI]"]
    rows = []
    for m in _compared(summary, methods_order):
        row = [f"{display_name(m)} vs {display_name(ref)}"]
        for k in summary["kinds"]:
            tests = summary["tests"][k].get(m)
            for name, (_, _, _, dec) in METRICS.items():
                t = tests[name] if tests else None
                if t is None:
                    row += ["–", "–"]
                else:
                    row += [format_p(t["p_value"]), f"{_fmt(t['median_difference'], dec)} "
                                                    f"[{t['ci_low']:.{dec}f}, {t['ci_high']:.{dec}f}]"]
        rows.append(row)
    return _markdown(header, rows)


_T2_CSV_FIELDS = ("n", "statistic", "p_value", "median_difference", "ci_low", "ci_high", "ci_method", "ci_coverage",
                  "mean_a", "mean_b")


def table2_csv(summary: dict, methods_order: Sequence[str] | None = None) -> str:
    """Table II as CSV, one row per (method, kind, metric) with the full test results; mean_a is the method's,
    mean_b the reference's."""
    header = ["method", "reference", "kind", "metric", "p_display", *_T2_CSV_FIELDS]
    rows = []
    for m in _compared(summary, methods_order):
        for k in summary["kinds"]:
            tests = summary["tests"][k].get(m)
            for name in METRICS:
                t = tests[name] if tests else None
                if t is not None:
                    rows.append([m, summary["reference"], k, name, format_p(t["p_value"]),
                                 *(t[f] for f in _T2_CSV_FIELDS)])
    return _csv(header, rows)


def json_safe(obj):
    """`obj` with NaN and infinities as None and numpy scalars and tuples as plain JSON values."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_tables(summary: dict, out_dir: str | Path, methods_order: Sequence[str] | None = None) -> list[Path]:
    """Write table1.md, table1.csv, table2.md, table2.csv and summary.json into out_dir (created if missing)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    texts = {"table1.md": table1_markdown(summary, methods_order), "table1.csv": table1_csv(summary, methods_order),
             "table2.md": table2_markdown(summary, methods_order), "table2.csv": table2_csv(summary, methods_order),
             "summary.json": json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n"}
    return [atomic_write_bytes(out / name, text.encode("utf-8")) for name, text in texts.items()]
