"""Landmark extraction benchmark: exact ordered landmark lists on the people-written instruction set (both halves:
its dev half and its held-out half have been seen while tuning the parser rules), on the project's own
133-instruction set, on the tuning set (instructions_tuning.json: styles unlike the others, written for the second
to tenth rounds of parser work, the sixth to tenth rounds' batches by writers blind to the parser, and tuned on as a
whole)
and, when they exist, on the eight fresh sets
(src/kiterunner/language/instructions_fresh.json, written after the second round's tuning, instructions_fresh2.json,
written and frozen before the third round's, instructions_fresh3.json, written and frozen before the fourth round's by
its tuner, instructions_fresh4.json, written blind to the parser and frozen before the eighth round's,
instructions_fresh5.json, written the same way and frozen before the tenth round's, instructions_fresh6.json, frozen
before the eleventh round's, instructions_fresh7.json, frozen before the twelfth round's, and
instructions_fresh8.json, frozen before the fourteenth round's; none seen while tuning: the honest tests, scored by
aggregate figures only);
avoided-landmark recall on the instructions that name landmarks to avoid; the time per instruction.

Targets (issue 13): >= 95% exact on the held-out sets never seen while tuning (every fresh set present; without
any, the people held-out half stands in, which is no longer honest) and on the project set; the avoided landmarks
found in >= 90% of the instructions that have them; <= 5 ms per instruction offline. Prints a table and a final JSON
line. The fresh sets' failures are listed only with --show-heldout-failures, so that looking at them is a deliberate
act (and once looked at, a set is no longer an honest test).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from pathlib import Path

from kiterunner.errors import KiterunnerError
from kiterunner.language import InstructionParse, make_extractor
from kiterunner.language.instruction_set import load_instruction_set, packaged_set_path

TARGET_EXACT, TARGET_AVOID, TARGET_MS = 0.95, 0.90, 5.0
DEV, PEOPLE_HELD, PROJECT = "people dev (tuned on)", "people held-out half (seen during tuning)", "project (133)"
TUNING = "tuning set (tuned on)"
# each fresh set's row name -> its packaged name (also its option, --NAME-set, and its JSON figures' suffix)
FRESH_KEYS = {"fresh held-out set (never seen while tuning)": "fresh",
              "second fresh held-out set (frozen before round 3)": "fresh2",
              "third fresh held-out set (frozen before round 4)": "fresh3",
              "fourth fresh held-out set (frozen before round 8)": "fresh4",
              "fifth fresh held-out set (frozen before round 10)": "fresh5",
              "sixth fresh held-out set (frozen before round 11)": "fresh6",
              "seventh fresh held-out set (frozen before round 12)": "fresh7",
              "eighth fresh held-out set (frozen before round 14)": "fresh8"}


def _parse(extractor, instruction: str) -> InstructionParse | str:
    try:
        return extractor.parse(instruction)
    except KiterunnerError as err:
        return f"<{type(err).__name__}>"


def score(extractor, examples) -> dict:
    """Exact ordered lists; on instructions with avoided landmarks, all of them found (recall) and exactly them;
    on those without, any avoided landmark reported (false avoid); on those with surfaces, exactly them."""
    exact = avoid_found = avoid_exact = false_avoid = stay_exact = 0
    with_avoid = [ex for ex in examples if ex.avoid]
    with_stay = [ex for ex in examples if ex.stay_on]
    failures = []
    for ex in examples:
        got = _parse(extractor, ex.instruction)
        phrases = got.phrases if isinstance(got, InstructionParse) else [got]
        avoid = set(got.avoid_phrases) if isinstance(got, InstructionParse) else set()
        stay = tuple(got.stay_on) if isinstance(got, InstructionParse) else ()
        ok = tuple(phrases) == ex.landmarks
        exact += ok
        if ex.avoid:
            avoid_found += set(ex.avoid) <= avoid
            avoid_exact += set(ex.avoid) == avoid
        else:
            false_avoid += bool(avoid)
        if ex.stay_on:
            stay_exact += stay == ex.stay_on
        if not ok or set(ex.avoid) != avoid:
            failures.append((ex, phrases, sorted(avoid)))
    n = max(len(examples), 1)
    return {"n": len(examples), "exact": exact / n, "n_avoid": len(with_avoid),
            "avoid_recall": avoid_found / max(len(with_avoid), 1), "avoid_exact": avoid_exact / max(len(with_avoid), 1),
            "false_avoid": false_avoid / max(len(examples) - len(with_avoid), 1),
            "stay_exact": stay_exact / max(len(with_stay), 1), "failures": failures}


def time_per_instruction(extractor, examples, repeats: int) -> float:
    """Median over `repeats` passes of the mean time per instruction, in ms (the machines are shared)."""
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for ex in examples:
            _parse(extractor, ex.instruction)
        per_call.append((time.perf_counter() - t0) / len(examples))
    return 1000 * statistics.median(per_call) if per_call else float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", choices=("offline", "openai"), default="offline")
    ap.add_argument("--repeats", type=int, default=5, help="timing repeats over the whole set (offline)")
    for row, key in FRESH_KEYS.items():
        ap.add_argument(f"--{key}-set", default=str(packaged_set_path(key)),
                        help=f"the {row.split(' (')[0]}, scored when the file exists (default: the packaged one)")
    ap.add_argument("--show-heldout-failures", action="store_true", help="also list the fresh sets' failures")
    args = ap.parse_args(argv)

    extractor = make_extractor(args.backend)
    people = load_instruction_set(name="people")
    project = load_instruction_set(name="project")
    tuning = load_instruction_set(name="tuning")
    parts = {DEV: [ex for ex in people if ex.split == "dev"],
             PEOPLE_HELD: [ex for ex in people if ex.split == "heldout"], PROJECT: project, TUNING: tuning}
    fresh_paths = {row: Path(getattr(args, f"{key}_set")) for row, key in FRESH_KEYS.items()}
    for name, fresh_path in fresh_paths.items():
        if fresh_path.exists():
            try:
                parts[name] = load_instruction_set(fresh_path)
            except KiterunnerError as err:
                sys.exit(f"benchmarks/language.py: {err}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = {name: score(extractor, examples) for name, examples in parts.items()}
    repeats = args.repeats if args.backend == "offline" else 0
    seen = people + project + tuning
    ms = time_per_instruction(extractor, seen, repeats)

    print(f"landmark extraction, backend={args.backend}")
    width = max(len(name) for name in results)
    print(f"{'set':{width}s} {'n':>4s} {'exact':>7s} {'n_avoid':>7s} {'avoid found':>11s} {'avoid exact':>11s} "
          f"{'false avoid':>11s} {'surfaces':>8s}")
    for name, r in results.items():
        print(f"{name:{width}s} {r['n']:4d} {100 * r['exact']:6.1f}% {r['n_avoid']:7d} "
              f"{100 * r['avoid_recall']:10.1f}% {100 * r['avoid_exact']:10.1f}% {100 * r['false_avoid']:10.1f}% "
              f"{100 * r['stay_exact']:7.1f}%")
    fresh_names = [name for name in FRESH_KEYS if name in results]
    if not fresh_names:
        print(f"no fresh held-out set at {' or '.join(map(str, fresh_paths.values()))}: the targets are checked on "
              "the people held-out half, which was seen during tuning")
    print(f"time per instruction: {ms:.3f} ms (median of {repeats} passes over {len(seen)})")
    if caught:
        print(f"{len(caught)} warnings, e.g. {caught[0].message}")
    for name in [n for n in results if n not in FRESH_KEYS or args.show_heldout_failures]:
        for ex, got, avoid in results[name]["failures"]:
            print(f"  {name} #{ex.id}: {ex.instruction}\n      want {list(ex.landmarks)} avoid {list(ex.avoid)}"
                  f"\n      got  {got} avoid {avoid}")
    for name in fresh_names:
        if results[name]["failures"] and not args.show_heldout_failures:
            print(f"  ({len(results[name]['failures'])} {FRESH_KEYS[name]}-set failures not shown; "
                  "--show-heldout-failures)")
    target_sets = fresh_names or [PEOPLE_HELD]
    proj = results[PROJECT]
    fresh_figures = {}
    for name, key in FRESH_KEYS.items():
        r = results.get(name)
        fresh_figures |= {f"exact_{key}": None if r is None else round(r["exact"], 4),
                          f"n_{key}": None if r is None else r["n"],
                          f"avoid_recall_{key}": None if r is None else round(r["avoid_recall"], 4),
                          f"false_avoid_{key}": None if r is None else round(r["false_avoid"], 4)}
    print(json.dumps({"benchmark": "language", "backend": args.backend,
                      "exact_people_dev": round(results[DEV]["exact"], 4),
                      "exact_people_heldout_seen": round(results[PEOPLE_HELD]["exact"], 4),
                      "exact_project": round(proj["exact"], 4),
                      "exact_tuning": round(results[TUNING]["exact"], 4), "n_tuning": results[TUNING]["n"],
                      **fresh_figures,
                      "avoid_recall_people_dev": round(results[DEV]["avoid_recall"], 4),
                      "avoid_recall_people_heldout_seen": round(results[PEOPLE_HELD]["avoid_recall"], 4),
                      "ms_per_instruction": round(ms, 4),
                      "targets_checked_on": target_sets, "targets_checked_on_unseen_set": bool(fresh_names),
                      "targets": {"exact": TARGET_EXACT, "avoid_recall": TARGET_AVOID, "ms": TARGET_MS},
                      "meets_targets": bool(proj["exact"] >= TARGET_EXACT and ms <= TARGET_MS and all(
                          results[name]["exact"] >= TARGET_EXACT and results[name]["avoid_recall"] >= TARGET_AVOID
                          for name in target_sets))}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
