"""`kiterunner experiment`: both tables, the paper's beside ours, figures, summary with timings and the report, from
a short run on a small park; resuming never repeats a trial; bad configurations are refused by name."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from kiterunner.errors import ConfigError
from kiterunner.evaluation.experiment import (
    PAPER_TABLE1,
    ExperimentConfig,
    paper_comparison_markdown,
    run_experiment,
    time_breakdown,
)
from kiterunner.evaluation.navigation import HarnessConfig, read_records

FAST = {"sampler": "ddim", "denoising_steps": 2}


def small(**kw) -> ExperimentConfig:
    h = dict(park_seed=3, size_m=70.0, trials=2, tasks=1, task_length_m=60.0, allow_training_seeds=True,
             methods=("gp-only", "kiterunner"), policy=FAST, time_factor=0.3, time_margin_s=8.0)
    h.update(kw)
    return ExperimentConfig(kinds=("structured",), harness=HarnessConfig(**h))


def test_experiment_writes_both_tables_the_paper_comparison_figures_and_report(tmp_path):
    out = tmp_path / "exp"
    summary = run_experiment(small(), out, progress=False)
    for name in ("table1.md", "table1.csv", "table2.md", "table2.csv", "summary.json", "paper_comparison.md",
                 "box_plots.png", "report.html", "structured/trials.jsonl"):
        assert (out / name).is_file(), name
    t1 = (out / "table1.md").read_text()
    assert "Ours(LP+GP)" in t1 and "Ours(GP)" in t1
    assert "Ours(GP) vs Ours(LP+GP)" in (out / "table2.md").read_text()
    comparison = (out / "paper_comparison.md").read_text()
    assert "| Structured | Ours(GP) |" in comparison and f"{PAPER_TABLE1['structured']['gp-only'][0]:.2f}" in comparison
    saved = json.loads((out / "summary.json").read_text())
    assert saved["time"]["structured"]["kiterunner"]["trials"] == 2 and saved["time"]["structured"]["kiterunner"]["worker_min"] > 0
    assert summary["groups"]["structured"]["gp-only"]["trials"] == 2
    page = (out / "report.html").read_text()
    assert "Where the time went" in page and "data:image/png;base64," in page and "Beside the paper" in page
    # A re-run with one more trial runs only that trial and keeps the others as they were.
    before = {(r["method"], r["trial"]): r for r in read_records(out / "structured")}
    run_experiment(small(trials=3), out, progress=False)
    after = read_records(out / "structured")
    assert sorted((r["method"], r["trial"]) for r in after) == sorted(
        (m, t) for m in ("gp-only", "kiterunner") for t in range(3))
    assert all(before[(r["method"], r["trial"])] == r for r in after if r["trial"] < 2)


def test_time_breakdown_totals_each_lockstep_group_once():
    rec = dict(kind="structured", method="m", compute_ms_per_cycle=10.0, planning_cycles=600)
    records = [dict(rec, group="m:0,1", group_wall_s=50.0), dict(rec, group="m:0,1", group_wall_s=60.0),
               dict(rec, group="m:2", group_wall_s=60.0)]
    t = time_breakdown(records)["structured"]["m"]
    assert t["worker_min"] == 2.0 and t["policy_min"] == 0.3 and t["policy_share"] == 0.15


def test_paper_comparison_leaves_missing_rows_out():
    summary = {"kinds": ["structured"], "groups": {"structured": {"kiterunner": {
        "ic_mean": 2.0, "pe_mean": 1.1, "et_mean": 500.0}}}, "tests": {"structured": {}}}
    text = paper_comparison_markdown(summary, ["vint", "kiterunner"])
    assert "ViNT" not in text and "| Structured | Ours(LP+GP) | 2.00 | 1.25 | 1.10 | 1.01 | 500.0 | 598.1 |" in text


def test_experiment_config_refuses_bad_kinds():
    h = HarnessConfig(methods=("kiterunner",))
    with pytest.raises(ConfigError, match="kinds"):
        ExperimentConfig(kinds=("structured", "structured"), harness=h)
    with pytest.raises(ConfigError, match="kinds"):
        ExperimentConfig(kinds=("forest",), harness=h)
    with pytest.raises(ConfigError, match="at least one"):
        ExperimentConfig(kinds=(), harness=h)


def test_experiment_command_writes_both_tables(tmp_path):
    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "kiterunner.cli", "experiment", "--kinds", "structured", "--trials", "1", "--tasks", "1",
           "--park-seed", "1001", "--size", "70", "--task-length", "60", "--methods", "gp-only", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (out / "table1.md").is_file() and (out / "table2.md").is_file() and (out / "report.html").is_file()
    assert json.loads(done.stdout.strip().splitlines()[-1])["kinds"]["structured"]["gp-only"]["trials"] == 1
    bad = subprocess.run([*cmd[:4], "forest", *cmd[5:]], capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "forest" in bad.stderr and "Traceback" not in bad.stderr
