"""Table I / Table II from synthetic trial records: two methods, two park kinds, 6 paired trials each."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from kiterunner.errors import ConfigError
from kiterunner.evaluation.tables import (display_name, format_p, summarise, table1_csv, table1_markdown,
                                          table2_csv, table2_markdown, write_tables)

KINDS = ("structured", "unstructured")


def record(method, kind, trial, *, ic, pe, et, success=True, status="ok", spl=0.8):
    return {"method": method, "kind": kind, "park_seed": 1000 + trial % 2, "task": trial // 2, "trial": 0,
            "status": status, "reason": None if status == "ok" else "boom", "success": success,
            "interventions": ic, "collisions": ic // 2, "path_length_m": 100.0 * (pe or 1.0),
            "optimal_length_m": 100.0, "pe": pe, "spl": spl, "execution_time_s": et, "landmarks": 3,
            "landmarks_reached": 3, "stopped_at_goal": success, "compute_ms_per_cycle": 40.0 + trial,
            "planning_cycles": 100, "path": [[0.0, 0.0], [1.0, 1.0]], "intervention_events": [],
            "policy_status": []}


@pytest.fixture(scope="module")
def records():
    rs = []
    for kind in KINDS:
        for t in range(6):
            rs.append(record("kiterunner", kind, t, ic=t % 2, pe=1.1 + 0.01 * t, et=100.0 + t))
            if t == 5:  # the baseline crashed on its last trial: no PE, failed
                rs.append(record("gnm", kind, t, ic=9, pe=None, et=300.0, success=False, status="crashed",
                                 spl=0.0))
            else:
                rs.append(record("gnm", kind, t, ic=3 + t, pe=1.5 + 0.02 * t, et=150.0 + 2 * t,
                                 success=t != 0, spl=0.6))
    return rs


def test_summary_groups(records):
    s = summarise(records)
    assert s["kinds"] == list(KINDS) and s["methods"] == ["gnm", "kiterunner"]
    ours = s["groups"]["structured"]["kiterunner"]
    assert ours["trials"] == 6 and ours["crashed"] == 0 and ours["success_rate"] == 1.0
    assert ours["ic_mean"] == pytest.approx(0.5)
    assert ours["ic_std"] == pytest.approx(np.std([0, 1, 0, 1, 0, 1], ddof=1))
    assert ours["pe_mean"] == pytest.approx(1.125)
    assert ours["et_mean"] == pytest.approx(102.5)
    assert ours["spl_mean"] == pytest.approx(0.8)
    assert ours["compute_ms_median"] == pytest.approx(42.5)
    gnm = s["groups"]["unstructured"]["gnm"]
    assert gnm["crashed"] == 1 and gnm["success_rate"] == pytest.approx(4 / 6)
    assert gnm["ic_mean"] == pytest.approx((3 + 4 + 5 + 6 + 7 + 9) / 6)  # the crash keeps its recorded IC
    assert gnm["pe_mean"] == pytest.approx(np.mean([1.5 + 0.02 * t for t in range(5)]))  # and has no PE
    assert gnm["pe_trials"] == 5
    assert gnm["spl_mean"] == pytest.approx(0.6 * 4 / 6)  # failed and crashed trials score 0


def test_interventions_counted_by_cause_and_collisions_by_what_was_hit():
    events = [{"t": 1.0, "kind": "collision", "x": 0.0, "y": 0.0, "with": "static"},
              {"t": 2.0, "kind": "off_route", "x": 0.0, "y": 0.0},
              {"t": 3.0, "kind": "collision", "x": 0.0, "y": 0.0, "with": "pedestrian"},
              {"t": 4.0, "kind": "collision", "x": 0.0, "y": 0.0, "with": "static"}]
    old = {**record("kiterunner", "structured", 1, ic=1, pe=1.1, et=100.0),
           "intervention_events": [{"t": 1.0, "kind": "collision", "x": 0.0, "y": 0.0}]}  # written before "with"
    rs = [{**record("kiterunner", "structured", 0, ic=4, pe=1.1, et=100.0), "intervention_events": events}, old]
    stats = summarise(rs)["groups"]["structured"]["kiterunner"]
    assert stats["interventions_by_cause"] == {"collision: pedestrian": 1, "collision: static": 2,
                                               "collision: unknown": 1, "off_route": 1}


def test_summary_tests_pair_trials(records):
    t = summarise(records)["tests"]["structured"]["gnm"]
    assert t["pairs"] == 6
    assert t["ic"]["n"] == 6 and t["et"]["n"] == 6
    assert t["pe"]["n"] == 5  # the crashed pair is dropped for PE only
    assert t["ic"]["median_difference"] > 0  # gnm needs more interventions than ours
    assert t["ic"]["p_value"] == pytest.approx(0.03125)  # all 6 differences positive, exact two-sided: 2/64
    assert "kiterunner" not in summarise(records)["tests"]["structured"]


def test_pairing_uses_only_common_trials_and_refuses_repeats(records):
    fewer = [r for r in records if not (r["method"] == "gnm" and r["park_seed"] == 1000)]
    assert summarise(fewer)["tests"]["structured"]["gnm"]["pairs"] == 3
    with pytest.raises(ConfigError, match="repeats"):
        summarise(records + records[:1])
    with pytest.raises(ConfigError, match="interventions"):
        summarise([{**records[0], "interventions": None}])
    with pytest.raises(ConfigError, match="lacks"):
        summarise([{k: v for k, v in records[0].items() if k != "pe"}])


def test_table1(records):
    s = summarise(records)
    md = table1_markdown(s, ["kiterunner", "gnm", "vint"])
    lines = md.strip().splitlines()
    assert lines[0].startswith("| Method | Structured IC | Structured PE | Structured ET (s) | Structured Success (%)")
    assert "Unstructured SPL" in lines[0]
    assert lines[2].startswith("| Ours(LP+GP) | 0.50 ± 0.55 | 1.12 ± 0.02 | 102.5 ± 1.9 | 100 | 0.80 |")
    assert lines[3].startswith("| GNM |")
    assert lines[4] == "| ViNT |" + " – |" * 10  # a method without trials shows dashes
    rows = list(csv.DictReader(io.StringIO(table1_csv(s, ["kiterunner", "gnm"]))))
    assert [r["name"] for r in rows] == ["Ours(LP+GP)", "GNM"]
    assert float(rows[0]["structured_ic_mean"]) == pytest.approx(0.5)
    assert float(rows[1]["unstructured_success_rate"]) == pytest.approx(4 / 6)


def test_table2(records):
    s = summarise(records)
    md = table2_markdown(s, ["kiterunner", "gnm"])
    lines = md.strip().splitlines()
    assert len(lines) == 3
    assert "Structured IC p" in lines[0] and "Unstructured PE Δ [95% CI]" in lines[0]
    assert lines[2].startswith("| GNM vs Ours(LP+GP) | 0.031 |")
    rows = list(csv.DictReader(io.StringIO(table2_csv(s, ["kiterunner", "gnm"]))))
    assert len(rows) == 6  # 2 kinds x IC, PE, ET
    pe = next(r for r in rows if r["kind"] == "structured" and r["metric"] == "pe")
    assert int(pe["n"]) == 5 and pe["ci_method"] == "exact"
    assert float(pe["ci_low"]) <= float(pe["median_difference"]) <= float(pe["ci_high"])


def test_format_and_names():
    assert format_p(0.0004) == "<0.001"
    assert format_p(0.001) == "0.001"
    assert format_p(0.04567) == "0.046"
    assert format_p(math.nan) == "–"
    assert [display_name(m) for m in ("kiterunner", "lp-only", "gp-only", "gnm", "vint", "nomad", "mine")] == \
        ["Ours(LP+GP)", "Ours(LP)", "Ours(GP)", "GNM", "ViNT", "NoMaD", "mine"]


def test_write_tables(records, tmp_path):
    # a single trial of a third method: its standard deviations are NaN and its CI unbounded
    s = summarise(records + [record("vint", "structured", 0, ic=2, pe=1.3, et=120.0)])
    paths = write_tables(s, tmp_path / "tables", ["kiterunner", "gnm", "vint"])
    assert sorted(p.name for p in paths) == ["summary.json", "table1.csv", "table1.md", "table2.csv", "table2.md"]
    assert all(p.stat().st_size > 0 for p in paths)
    loaded = json.loads((tmp_path / "tables" / "summary.json").read_text())
    assert loaded["groups"]["structured"]["vint"]["ic_std"] is None
    assert loaded["tests"]["structured"]["vint"]["ic"]["ci_low"] is None
    assert "ViNT vs Ours(LP+GP) | 1.000 | 2.00 [-inf, inf]" in (tmp_path / "tables" / "table2.md").read_text()
