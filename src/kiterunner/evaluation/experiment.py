"""`kiterunner experiment`: the paper's comparison (Table I: IC, PE, ET; Table II: Wilcoxon p-values) in one command.

Every method of the experiment (by default the paper's six rows: ViNT, GNM, NoMaD, Ours(LP), Ours(GP), Ours(LP+GP))
drives the same paired trials in a held-out park of each kind through the navigation harness
(`evaluation.navigation`): OUT/<kind>/ holds that kind's park assets, its trial records (JSONL, resumable), its own
tables and the driven paths on its orthophoto. OUT itself gets both kinds together: table1.md/.csv (with success
and SPL), table2.md/.csv (p-values and Hodges-Lehmann shifts with 95 % confidence intervals against Ours(LP+GP)),
the paper's tables beside ours (paper_comparison.md), box plots, summary.json (with where the time went) and a
self-contained report.html. A re-run resumes: trials already recorded are never run again.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Sequence

from kiterunner.catalogue import KINDS
from kiterunner.errors import ConfigError
from kiterunner.evaluation.navigation import HarnessConfig
from kiterunner.evaluation.tables import PAPER_ROWS
REFERENCE = "kiterunner"
# The paper's Table I (IC, PE, ET in s) and Table II (p-values of IC and PE against Ours(LP+GP); "<0.001" as 0.001).
PAPER_TABLE1 = {
    "structured": {"vint": (13.25, 1.21, 718.64), "gnm": (11.05, 1.15, 673.52), "nomad": (6.10, 1.07, 628.47),
                   "lp-only": (5.05, 1.03, 615.28), "gp-only": (5.65, 1.12, 654.19),
                   "kiterunner": (1.25, 1.01, 598.12)},
    "unstructured": {"vint": (20.15, 1.26, 862.37), "gnm": (18.25, 1.23, 835.91), "nomad": (15.05, 1.17, 792.56),
                     "lp-only": (12.10, 1.05, 738.44), "gp-only": (15.60, 1.20, 817.35),
                     "kiterunner": (4.05, 1.02, 650.35)},
}
PAPER_TABLE2 = {
    "structured": {"vint": ("<0.001", "<0.001"), "gnm": ("<0.001", "0.001"), "nomad": ("0.003", "0.008"),
                   "lp-only": ("0.017", "0.032"), "gp-only": ("0.002", "0.003")},
    "unstructured": {"vint": ("<0.001", "0.001"), "gnm": ("0.001", "0.002"), "nomad": ("0.004", "0.012"),
                     "lp-only": ("0.028", "0.049"), "gp-only": ("0.005", "0.007")},
}


@dataclass(frozen=True)
class ExperimentConfig:
    """The kinds of park to run and the harness settings shared by all of them (`harness.kind` is replaced by
    each kind in turn; its methods, trials, park seed, workers and policy overrides apply to every kind)."""

    kinds: tuple[str, ...] = KINDS
    harness: HarnessConfig = field(default_factory=lambda: HarnessConfig(methods=PAPER_ROWS))

    def __post_init__(self) -> None:
        object.__setattr__(self, "kinds", tuple(self.kinds))
        if not self.kinds:
            raise ConfigError("give at least one park kind")
        bad = [k for k in self.kinds if k not in KINDS]
        if bad or len(set(self.kinds)) != len(self.kinds):
            raise ConfigError(f"kinds must be distinct names from {KINDS}, got {list(self.kinds)}")
        if not isinstance(self.harness, HarnessConfig):
            raise ConfigError("ExperimentConfig.harness must be a HarnessConfig")

    def for_kind(self, kind: str) -> HarnessConfig:
        return replace(self.harness, kind=kind)

    @property
    def reference(self) -> str:
        return REFERENCE if REFERENCE in self.harness.methods else self.harness.methods[-1]


def time_breakdown(records: Sequence[dict]) -> dict:
    """Per kind and method: worker minutes (each lockstep group's wall time, summed over groups) and the share of
    them the policy spent planning (median planning cycle x cycles, summed over trials); the rest is the simulator,
    rendering and the harness."""
    out: dict = {}
    for kind in sorted({r["kind"] for r in records}):
        out[kind] = {}
        for m in sorted({r["method"] for r in records if r["kind"] == kind}):
            rs = [r for r in records if r["kind"] == kind and r["method"] == m]
            groups: dict[str, float] = {}
            for r in rs:
                if r.get("group") is not None and r.get("group_wall_s") is not None:
                    groups[r["group"]] = max(groups.get(r["group"], 0.0), float(r["group_wall_s"]))
            worker_s = sum(groups.values())
            policy_s = sum((r["compute_ms_per_cycle"] or 0.0) * r["planning_cycles"] / 1000.0 for r in rs)
            out[kind][m] = {"trials": len(rs), "worker_min": round(worker_s / 60.0, 2),
                            "policy_min": round(policy_s / 60.0, 2),
                            "policy_share": round(policy_s / worker_s, 3) if worker_s > 0 else None}
    return out


def paper_comparison_markdown(summary: dict, methods: Sequence[str]) -> str:
    """Ours beside the paper's Table I (IC, PE, ET) and Table II (p of IC and PE), a row per method and kind."""
    from kiterunner.evaluation.tables import display_name, format_p, kind_name

    def num(v: float | None, d: int) -> str:
        return "–" if v is None or not math.isfinite(v) else f"{v:.{d}f}"

    lines = ["| Park | Method | IC ours | IC paper | PE ours | PE paper | ET (s) ours | ET (s) paper | p(IC) ours "
             "| p(IC) paper | p(PE) ours | p(PE) paper |", "|" + " --- |" * 12]
    for kind in summary["kinds"]:
        for m in methods:
            g = summary["groups"][kind].get(m)
            if g is None:
                continue
            paper = PAPER_TABLE1.get(kind, {}).get(m, (None, None, None))
            p_paper = PAPER_TABLE2.get(kind, {}).get(m, ("–", "–"))
            t = summary["tests"][kind].get(m) or {}
            p_ic = format_p(t["ic"]["p_value"]) if t.get("ic") else "–"
            p_pe = format_p(t["pe"]["p_value"]) if t.get("pe") else "–"
            lines.append(f"| {kind_name(kind)} | {display_name(m)} | {num(g['ic_mean'], 2)} | {num(paper[0], 2)} | "
                         f"{num(g['pe_mean'], 2)} | {num(paper[1], 2)} | {num(g['et_mean'], 1)} | {num(paper[2], 1)} | "
                         f"{p_ic} | {p_paper[0]} | {p_pe} | {p_paper[1]} |")
    return "\n".join(lines) + "\n"


def run_experiment(cfg: ExperimentConfig, out: str | Path, *, ray_address: str | None = None,
                   progress: bool = True) -> dict:
    """Run (or resume) every kind's trials, then write the combined tables, figures, summary and report into
    `out`; returns the summary (the tables' statistics plus timings)."""
    from kiterunner.evaluation.navigation import read_records, run_evaluation
    from kiterunner.outputs import prepare_output_dir

    out = prepare_output_dir(out, "experiment")
    methods = list(cfg.harness.methods)
    wall: dict[str, float] = {}
    records: list[dict] = []
    for kind in cfg.kinds:
        t0 = time.time()
        run_evaluation(cfg.for_kind(kind), out / kind, ray_address=ray_address, progress=progress)
        wall[kind] = time.time() - t0
        records += [r for r in read_records(out / kind)
                    if r["kind"] == kind and r["park_seed"] == cfg.harness.park_seed and r["method"] in methods
                    and r["trial"] < cfg.harness.trials]
    return write_experiment_outputs(cfg, out, records, wall)


def write_experiment_outputs(cfg: ExperimentConfig, out: Path, records: list[dict], wall: dict[str, float]) -> dict:
    from kiterunner.evaluation.figures import box_plots
    from kiterunner.evaluation.tables import json_safe, summarise, write_tables
    from kiterunner.outputs import atomic_write_bytes

    methods = list(cfg.harness.methods)
    summary = summarise(records, reference=cfg.reference)
    summary["config"] = json_safe({"kinds": list(cfg.kinds), **asdict(cfg.harness)})
    summary["wall_min_this_run"] = {k: round(v / 60.0, 2) for k, v in wall.items()}
    summary["time"] = time_breakdown(records)
    write_tables(summary, out, methods)  # with summary.json, timings included
    atomic_write_bytes(out / "paper_comparison.md", paper_comparison_markdown(summary, methods).encode())
    box_plots(records, out / "box_plots.png", methods)
    _report(cfg, out, summary, methods)
    return summary


def _report(cfg: ExperimentConfig, out: Path, summary: dict, methods: list[str]) -> Path:
    from kiterunner.evaluation.report import ReportSection, markdown_table_to_rows, write_report
    from kiterunner.evaluation.tables import display_name, kind_name

    h = cfg.harness
    iv = h.interventions
    setup = ReportSection("Setup", paragraphs=[
        f"Held-out park seed {h.park_seed} of each kind ({', '.join(kind_name(k) for k in cfg.kinds)}), "
        f"{h.size_m:.0f} m parks, {h.trials} paired trials per method cycling through {h.tasks} tasks of 3-5 "
        "landmarks (about 405 m structured / 430 m unstructured of ground-truth optimal path), with pedestrians and "
        "vehicles. Every method gets the same instruction, the same language module (landmarks, node scores, route) "
        "and the same exploration graph; trial i starts from the same place, time and sensor-noise seed for every "
        "method.",
        f"Interventions: every collision; leaving the route corridor by more than {iv.corridor_m:g} m; no progress "
        f"of {iv.progress_m:g} m within {iv.no_progress_s:g} s. Each puts the robot back {iv.reset_ahead_m:g} m "
        f"ahead on the route; after {iv.max_interventions} the trial is failed. PE = (driven + carried) length / "
        "optimal length; success = every landmark reached in order and stopped at the last.",
        f"Policy overrides: {json.dumps(h.policy) if h.policy else 'none (DDPM-50 for the diffusion planners)'}."])
    tables = ReportSection("Table I and Table II (measured)")
    for name in ("table1.md", "table2.md"):
        tables.tables.append(markdown_table_to_rows((out / name).read_text()))
    paper = ReportSection("Beside the paper", paragraphs=[
        "The paper's figures come from real robots in two real parks; ours from simulated parks on held-out seeds. "
        "p-values: two-sided Wilcoxon signed-rank tests of each method against Ours(LP+GP) over the paired trials."],
        tables=[markdown_table_to_rows((out / "paper_comparison.md").read_text())])
    figures = ReportSection("Figures", images=[(out / "box_plots.png", "IC, PE and ET per method and park kind")])
    for kind in cfg.kinds:
        for png in sorted((out / kind).glob("paths_task*.png")):
            figures.images.append((png, f"{kind_name(kind)}, {png.stem.replace('paths_', '')}: driven paths on the "
                                        "orthophoto, the optimal path in black, interventions as crosses"))
    rows = []
    for kind, by_method in summary["time"].items():
        for m in methods:
            t = by_method.get(m)
            if t:
                share = "–" if t["policy_share"] is None else f"{100 * t['policy_share']:.0f}%"
                rows.append([kind_name(kind), display_name(m), str(t["trials"]), f"{t['worker_min']:.1f}",
                             f"{t['policy_min']:.1f}", share])
    timing = ReportSection("Where the time went", paragraphs=[
        "Worker minutes: the wall time of each lockstep group of trials, summed over groups (groups run in parallel "
        "on the workers). Policy: the time the method spent planning; the rest is the simulator, camera rendering "
        "and the harness. This run's wall time per kind (resumed trials excluded): "
        + ", ".join(f"{kind_name(k)} {v:.1f} min" for k, v in summary["wall_min_this_run"].items()) + "."],
        tables=[(["Park", "Method", "Trials", "Worker min", "Policy min", "Policy share"], rows)])
    return write_report(out / "report.html", "KiteRunner experiment: the paper's Table I and II",
                        [setup, tables, paper, figures, timing],
                        subtitle=f"{', '.join(display_name(m) for m in methods)}; {h.trials} trials per method")


__all__ = ["ExperimentConfig", "PAPER_TABLE1", "PAPER_TABLE2", "run_experiment", "time_breakdown",
           "paper_comparison_markdown", "write_experiment_outputs"]
