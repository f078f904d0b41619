"""Landmark extraction benchmark: exact ordered match of the extracted landmark lists on the project's
instruction set, on its dev part (used to tune the parser rules) and its held-out part (never used for tuning).

Target (issue 5): >= 95% exact ordered match on the set. Also reports landmark precision/recall (order-free) and
the time per instruction (median over repeats; the machines are shared). Prints a table and a final JSON line.
Held-out failures are listed only with --show-heldout-failures, so that looking at them is a deliberate act.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from collections import Counter

from kiterunner.errors import KiterunnerError
from kiterunner.language import make_extractor
from kiterunner.language.instruction_set import SPLITS, load_instruction_set


def score(extractor, examples) -> dict:
    exact = tp = n_pred = n_true = 0
    failures = []
    for ex in examples:
        try:
            got = extractor.extract(ex.instruction)
        except KiterunnerError as err:
            got = [f"<{type(err).__name__}>"]
        exact += tuple(got) == ex.landmarks
        if tuple(got) != ex.landmarks:
            failures.append((ex, got))
        overlap = Counter(got) & Counter(ex.landmarks)
        tp += sum(overlap.values())
        n_pred += len(got)
        n_true += len(ex.landmarks)
    return {"n": len(examples), "exact": exact / max(len(examples), 1), "precision": tp / max(n_pred, 1),
            "recall": tp / max(n_true, 1), "failures": failures}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", choices=("offline", "openai"), default="offline")
    ap.add_argument("--set", dest="set_path", help="instruction set JSON (default: the packaged one)")
    ap.add_argument("--repeats", type=int, default=5, help="timing repeats over the whole set (offline)")
    ap.add_argument("--show-heldout-failures", action="store_true")
    args = ap.parse_args(argv)

    extractor = make_extractor(args.backend)
    examples = load_instruction_set(args.set_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = {split: score(extractor, [ex for ex in examples if ex.split == split]) for split in SPLITS}
        results["all"] = score(extractor, examples)
    repeats = args.repeats if args.backend == "offline" else 0
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for ex in examples:
            try:
                extractor.extract(ex.instruction)
            except KiterunnerError:
                pass
        per_call.append((time.perf_counter() - t0) / len(examples))
    ms = 1000 * statistics.median(per_call) if per_call else float("nan")

    print(f"landmark extraction, backend={args.backend}, {len(examples)} instructions")
    print(f"{'split':8s} {'n':>4s} {'exact':>7s} {'prec':>6s} {'recall':>6s}")
    for split in (*SPLITS, "all"):
        r = results[split]
        print(f"{split:8s} {r['n']:4d} {100 * r['exact']:6.1f}% {100 * r['precision']:5.1f}% {100 * r['recall']:5.1f}%")
    print(f"time per instruction: {ms:.3f} ms (median of {repeats} passes)")
    if caught:
        print(f"{len(caught)} warnings, e.g. {caught[0].message}")
    shown = ["dev"] + (["heldout"] if args.show_heldout_failures else [])
    for split in shown:
        for ex, got in results[split]["failures"]:
            print(f"  {split} #{ex.id}: {ex.instruction}\n      want {list(ex.landmarks)}\n      got  {got}")
    if results["heldout"]["failures"] and not args.show_heldout_failures:
        print(f"  ({len(results['heldout']['failures'])} held-out failures not shown; --show-heldout-failures)")
    target = 0.95
    print(json.dumps({"benchmark": "language", "backend": args.backend, "n": len(examples),
                      "exact_dev": round(results["dev"]["exact"], 4),
                      "exact_heldout": round(results["heldout"]["exact"], 4),
                      "exact_all": round(results["all"]["exact"], 4),
                      "precision_all": round(results["all"]["precision"], 4),
                      "recall_all": round(results["all"]["recall"], 4),
                      "ms_per_instruction": round(ms, 4), "target_exact": target,
                      "meets_target": results["all"]["exact"] >= target}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
