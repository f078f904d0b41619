"""Does the offline parser's learned part help? (issue 13: "where a rule cannot generalise, a learned component ...
may help; measure whether it does").

The learned part is the place filter (`kiterunner.language.place_filter`): the landmarks the rules read that name no
park object the parser knows go through a logistic regression on their MiniLM embedding, trained on the tuned-on
sets, and those below its threshold are dropped. Measured three ways, each against the rules alone:
  * leave one name out on the tuned-on sets (every occurrence of a name held out together);
  * the newest tuning batches held out (`--held-out-ids`, default the twelfth round's 5001-5398: writers the filter
    never saw; trained on the rest);
  * the shipped filter on every fresh held-out set (aggregate figures only; never tuned on).
Prints a table and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np
import torch
from tqdm import tqdm

from kiterunner.language.instruction_set import load_instruction_set
from kiterunner.language.place_filter import (
    TUNED_ON,
    PlaceFilter,
    PlaceFilterConfig,
    UnknownWords,
    fit_logistic,
    judged_landmarks,
    read_all,
    shipped_place_filter,
    train_place_filter,
    without_landmarks,
)
from kiterunner.language.rules import RuleBasedExtractor

FRESH = ("fresh", "fresh2", "fresh3", "fresh4", "fresh5", "fresh6", "fresh7", "fresh8")


def exact(readings, examples) -> int:
    return sum(r is not None and r.phrases == list(ex.landmarks) for r, ex in zip(readings, examples))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held-out-ids", default="5001-5398", help="tuning-set ids held out of training, FIRST-LAST")
    args = ap.parse_args(argv)
    lo, hi = (int(x) for x in args.held_out_ids.split("-"))
    config = PlaceFilterConfig()
    rules, judged = RuleBasedExtractor(), UnknownWords()
    shipped = shipped_place_filter()

    # 1. Leave one name out on the tuned-on sets.
    tuned = [ex for name in TUNED_ON for ex in load_instruction_set(name=name)]
    readings = read_all(rules, tqdm(tuned, desc="reading the tuned-on sets", leave=False))
    found = judged_landmarks(readings, tuned, judged)
    names, labels = [name for _, _, name, _ in found], [label for *_, label in found]
    features = torch.from_numpy(PlaceFilter.embed(names))
    y = torch.tensor(labels)
    groups: dict[str, list[int]] = defaultdict(list)
    for i, name in enumerate(names):
        groups[name].append(i)
    p_out = np.zeros(len(names))
    for idx in tqdm(groups.values(), desc="leave one name out", leave=False):
        keep = torch.ones(len(names), dtype=torch.bool)
        keep[idx] = False
        w, b = fit_logistic(features[keep], y[keep], config.l2)
        p_out[idx] = torch.sigmoid(features[idx] @ w + b).numpy()
    drop: dict[int, set[int]] = defaultdict(set)
    for (i, k, _, _), p in zip(found, p_out):
        if p < config.threshold:
            drop[i].add(k)
    loo = [None if r is None else without_landmarks(r, drop[i]) for i, r in enumerate(readings)]
    yy = np.array(labels) > 0
    loo_row = {"n": len(tuned), "rules": exact(readings, tuned), "filtered": exact(loo, tuned),
               "judged": len(names), "kept_right": float(np.mean(p_out[yy] >= config.threshold)),
               "dropped_wrong": float(np.mean(p_out[~yy] < config.threshold))}

    # 2. The newest batches held out.
    held = [ex for ex in load_instruction_set(name="tuning") if lo <= ex.id <= hi]
    partial, _ = train_place_filter(config, exclude_ids=(lo, hi))
    held_rules = read_all(rules, held)
    held_row = {"n": len(held), "rules": exact(held_rules, held),
                "filtered": exact([r if r is None else partial.apply(r) for r in held_rules], held)}

    # 3. The shipped filter on the fresh sets.
    fresh = {}
    for name in FRESH:
        examples = load_instruction_set(name=name)
        rs = read_all(rules, examples)
        fresh[name] = {"n": len(examples), "rules": exact(rs, examples),
                       "filtered": exact([r if r is None else shipped.apply(r) for r in rs], examples)}

    print(f"the place filter (threshold {config.threshold}, l2 {config.l2}) against the rules alone: exact lists")
    print(f"  leave one name out, tuned-on sets: {loo_row['rules']} -> {loo_row['filtered']} of {loo_row['n']} "
          f"({loo_row['judged']} judged landmarks; right ones kept {100 * loo_row['kept_right']:.0f} %, wrong ones "
          f"dropped {100 * loo_row['dropped_wrong']:.0f} %)")
    print(f"  tuning ids {lo}-{hi} held out of training: {held_row['rules']} -> {held_row['filtered']} of "
          f"{held_row['n']}")
    for name, r in fresh.items():
        print(f"  {name:7s} (shipped filter): {r['rules']} -> {r['filtered']} of {r['n']}")
    print(json.dumps({"benchmark": "language_learned", "leave_one_name_out": loo_row, "held_out_batches": held_row,
                      "held_out_ids": [lo, hi], "fresh": fresh}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
