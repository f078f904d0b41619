"""Does a learned component help the offline landmark parser? (issue 13: "where a rule cannot generalise, a learned
component ... may help; measure whether it does").

The component measured: a filter of the parser's landmarks that name no park object the parser knows (no word of
the catalogue or of the park nouns, every word English, so not a misspelt name): 'the gazebo', 'the tennis court',
'the gloves' are places or things to fetch in the labels' convention, 'the level', 'the number 9', 'glory' are not.
Rules cannot list every English word, so this is where a sentence encoder could generalise: the phrase's MiniLM
embedding (the one pretrained model that installs offline) into a class-balanced L2 logistic regression, trained on
the parser's own such landmarks on the sets it was tuned on (tuning, people, project), labelled by whether the
hand labels have them. A landmark it puts below `--threshold` is dropped (never the instruction's only one).

Measured: leave-one-name-out on the tuned-on sets (every occurrence of a name held out together), the exact ordered
lists of those sets with the held-out predictions applied, and the filter trained on all of them applied to each
fresh held-out set (aggregate figures only; never tuned on). Decided before the fresh sets were scored: the parser
ships the filter only if leave-one-name-out gains at least half a point of exact lists on the tuned-on sets.
Prints a table and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np
import torch
from tqdm import tqdm

from kiterunner.errors import KiterunnerError
from kiterunner.language import InstructionParse, make_extractor
from kiterunner.language.instruction_set import load_instruction_set
from kiterunner.language.lexicon import PARK_NOUNS, catalogue_lexicon, english_words

TUNED_ON = ("tuning", "people", "project")
SHIP_GAIN = 0.005  # the gain of exact lists (leave-one-name-out, tuned-on sets) the filter must bring to ship


class UnknownWords:
    """Which landmark names the filter judges: no word the parser knows as a park object, every word English."""

    def __init__(self) -> None:
        names, _ = catalogue_lexicon()
        names = names | PARK_NOUNS
        self.nouns = {n.split()[-1] for n in names}
        self.words = {w for n in names for w in n.split()}
        self.english = english_words()

    def __call__(self, name: str) -> bool:
        ws = name.split()
        if any(w in self.nouns or w[:-1] in self.nouns or w[:-2] in self.nouns for w in ws):  # 'benches'
            return False
        return all(w in self.english or w.rstrip("s") in self.english or w in self.words or not w.isalpha()
                   for w in ws)


def parse(extractor, instruction: str) -> InstructionParse | None:
    try:
        return extractor.parse(instruction)
    except KiterunnerError:
        return None


def fit(features: torch.Tensor, labels: torch.Tensor, l2: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Class-balanced L2 logistic regression (full-batch L-BFGS from zeros: deterministic)."""
    w = torch.zeros(features.shape[1], requires_grad=True)
    b = torch.zeros(1, requires_grad=True)
    pos = labels.mean().clamp(1e-3, 1 - 1e-3)
    weight = torch.where(labels > 0, 0.5 / pos, 0.5 / (1 - pos))
    opt = torch.optim.LBFGS([w, b], max_iter=200)

    def closure():
        opt.zero_grad()
        loss = (weight * torch.nn.functional.binary_cross_entropy_with_logits(features @ w + b, labels,
                                                                              reduction="none")).mean()
        loss = loss + l2 * (w * w).sum()
        loss.backward()
        return loss

    opt.step(closure)
    return w.detach(), b.detach()


def filtered(result: InstructionParse | None, drop: set[int]) -> list[str]:
    """The parse's landmark phrases without the dropped ones (all of them when every one would go)."""
    if result is None:
        return ["<no parse>"]
    kept = [lm.phrase for k, lm in enumerate(result.landmarks) if k not in drop]
    return kept or result.phrases


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threshold", type=float, default=0.3, help="drop a judged landmark below this probability")
    ap.add_argument("--l2", type=float, default=1e-3, help="L2 weight of the logistic regression")
    args = ap.parse_args(argv)
    from kiterunner.language.matching_kite import TextTower

    extractor, judged = make_extractor("offline"), UnknownWords()
    tuned = [(ex, parse(extractor, ex.instruction)) for name in TUNED_ON
             for ex in tqdm(load_instruction_set(name=name), desc=f"parsing {name}", leave=False)]
    names, labels, where = [], [], []
    for i, (ex, result) in enumerate(tuned):
        for k, lm in enumerate(result.landmarks if result else ()):
            if judged(lm.name):
                names.append(lm.name)
                labels.append(float(lm.phrase in ex.landmarks))
                where.append((i, k))
    if not names or len(set(labels)) < 2:
        raise SystemExit("benchmarks/language_learned.py: too few judged landmarks of both kinds to train on")
    tower = TextTower()
    features = torch.from_numpy(tower.encode(names))
    y = torch.tensor(labels)
    groups: dict[str, list[int]] = defaultdict(list)
    for i, name in enumerate(names):
        groups[name].append(i)
    held_out = np.zeros(len(names))
    for name, idx in tqdm(groups.items(), desc="leave one name out", leave=False):
        keep = torch.ones(len(names), dtype=torch.bool)
        keep[idx] = False
        w, b = fit(features[keep], y[keep], args.l2)
        held_out[idx] = torch.sigmoid(features[idx] @ w + b).numpy()
    drop: dict[int, set[int]] = defaultdict(set)
    for (i, k), p in zip(where, held_out):
        if p < args.threshold:
            drop[i].add(k)
    before = sum(r is not None and r.phrases == list(ex.landmarks) for ex, r in tuned)
    after = sum(filtered(r, drop[i]) == list(ex.landmarks) for i, (ex, r) in enumerate(tuned))
    yy = np.array(labels) > 0
    kept_right = float(np.mean(held_out[yy] >= args.threshold))
    dropped_wrong = float(np.mean(held_out[~yy] < args.threshold))
    gain = (after - before) / len(tuned)
    ships = gain >= SHIP_GAIN

    w, b = fit(features, y, args.l2)
    fresh = {}
    for name in ("fresh", "fresh2", "fresh3", "fresh4", "fresh5", "fresh6", "fresh7"):
        examples = load_instruction_set(name=name)
        n0 = n1 = judged_n = 0
        for ex in examples:
            r = parse(extractor, ex.instruction)
            ks = [k for k, lm in enumerate(r.landmarks if r else ()) if judged(lm.name)]
            dropped = set()
            if ks:
                judged_n += len(ks)
                p = torch.sigmoid(torch.from_numpy(tower.encode([r.landmarks[k].name for k in ks])) @ w + b).numpy()
                dropped = {k for k, q in zip(ks, p) if q < args.threshold}
            n0 += r is not None and r.phrases == list(ex.landmarks)
            n1 += filtered(r, dropped) == list(ex.landmarks)
        fresh[name] = {"n": len(examples), "judged": judged_n, "exact": n0 / len(examples),
                       "exact_filtered": n1 / len(examples)}

    print(f"learned place filter: MiniLM + logistic regression (l2 {args.l2}, threshold {args.threshold})")
    print(f"judged landmarks on the tuned-on sets: {len(names)} ({int(sum(labels))} right, "
          f"{len(names) - int(sum(labels))} wrong), {len(groups)} names")
    print(f"leave one name out: right ones kept {100 * kept_right:.0f} %, wrong ones dropped "
          f"{100 * dropped_wrong:.0f} %; exact lists {before} -> {after} of {len(tuned)} "
          f"({100 * gain:+.2f} points): {'ships' if ships else 'not shipped'} "
          f"(needs {100 * SHIP_GAIN:+.1f})")
    for name, r in fresh.items():
        print(f"  {name:7s} n {r['n']:3d}  judged {r['judged']:3d}  exact {100 * r['exact']:5.1f} % -> "
              f"{100 * r['exact_filtered']:5.1f} % with the filter")
    print(json.dumps({"benchmark": "language_learned", "judged": len(names), "right": int(sum(labels)),
                      "loo_kept_right": round(kept_right, 4), "loo_dropped_wrong": round(dropped_wrong, 4),
                      "tuned_exact_before": before, "tuned_exact_after": after, "tuned_n": len(tuned),
                      "ships": ships, "fresh": fresh}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
