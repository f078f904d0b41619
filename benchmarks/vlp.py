"""Vision-Language Processor benchmark: landmark-to-node retrieval and ordered routes on held-out parks, and route
planning time on a 5,000-node graph; with --tune, the sweep that chooses the route scoring on training parks.

    python benchmarks/vlp.py [--seeds 1000-1003] [--kinds structured unstructured] [--matcher DIR]
                             [--graphs DIR] [--routes 20] [--beta B] [--scores cosine|zscore|softmax]
                             [--hops K] [--peak-weight W]
    python benchmarks/vlp.py --tune [--seeds 900-903] [--graphs DIR] [--routes 40]
    python benchmarks/vlp.py --calibrate [--seeds 900-901] [--graphs DIR]

Targets (issue #5): top-1 node within 10 m of the true landmark >= 90% on parks never trained on; routes that
visit every landmark in the right order >= 90%; planning on a 5,000-node graph <= 50 ms (median).
--tune runs only on training-range parks (seeds < 1000; 900-999 are never used for the matcher's views) and prints
route-order success for every (scores, beta[, temperature]) of the grid, pooled and per kind; the defaults of
RouteConfig come from that sweep. --calibrate (training parks too) prints the best-node similarity of the landmarks
each park has against that of catalogue landmarks it lacks: the no-match threshold of the route seam
(kiterunner.navigation.route.DEFAULT_MIN_MATCH_SCORE) is chosen between them. Exploration graphs are cached in
--graphs (built on first use).
Prints a table and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
import torch

TARGETS = {"retrieval_top1_10m": 0.90, "route_order_success": 0.90, "plan_5000_ms": 50.0}
# A first sweep also had beta 3e-3 and temperature 0.03: worse everywhere on the training parks.
BETAS = (1e-5, 1e-4, 3e-4, 1e-3)
TEMPERATURES = (0.01,)
HOPS = (0, 1, 2, 3, 4, 5)
# Share of a node's own S kept beside its neighbourhood mean (RouteConfig.peak_weight), for hops > 0.
PEAK_WEIGHTS = (0.0, 0.25, 0.5)


def tuning_grid() -> list:
    from kiterunner.graph.route import RouteConfig

    grid = []
    for h, w in [(h, w) for h in HOPS for w in (PEAK_WEIGHTS if h else (0.0,))]:
        grid += [RouteConfig(beta=b, scores="cosine", neighbourhood_hops=h, peak_weight=w) for b in BETAS]
        # z-scores are in standard deviations (about 10x a cosine difference): the same betas, scaled.
        grid += [RouteConfig(beta=b * 10, scores="zscore", neighbourhood_hops=h, peak_weight=w) for b in BETAS]
        # Probabilities sum to 1 over the nodes: a matched node holds about 0.01-0.5 of it.
        grid += [RouteConfig(beta=b, scores="softmax", temperature=t, neighbourhood_hops=h, peak_weight=w)
                 for t in TEMPERATURES for b in BETAS]
    return grid


def tune(cases: list, routes_per_park: int) -> dict:
    from kiterunner.evaluation.retrieval import sweep_route_configs

    rows = sweep_route_configs(cases, tuning_grid())
    kinds = sorted(rows[0]["by_kind"])
    print(f"{'hops':>4s} {'peak':>4s} {'scores':8s} {'beta':>8s} {'temp':>6s} {'pooled':>7s} "
          + " ".join(f"{k:>12s}" for k in kinds))
    for r in rows:
        t = "" if r["temperature"] is None else f"{r['temperature']:.2f}"
        print(f"{r['hops']:4d} {r['peak_weight']:4.2f} {r['scores']:8s} {r['beta']:8.0e} {t:>6s} "
              f"{r['route_order_success']:7.3f} "
              + " ".join(f"{r['by_kind'][k]:12.3f}" for k in kinds), flush=True)
    # Ties go to fewer hops, then the plain mean, then the paper's cosine score, then the larger beta (shorter
    # routes, same success).
    best = max(rows, key=lambda r: (r["route_order_success"], -r["hops"], -r["peak_weight"], r["scores"] == "cosine",
                                    r["beta"]))
    print(f"best: hops {best['hops']} peak weight {best['peak_weight']:g} scores {best['scores']} beta {best['beta']:g}"
          + ("" if best["temperature"] is None else f" temperature {best['temperature']:g}")
          + f" -> {best['route_order_success']:.3f} on {best['routes']} training routes")
    return {"mode": "tune", "parks": [c.park for c in cases], "routes_per_park": routes_per_park, "sweep": rows,
            "best": best}


def calibrate(kinds: list[str], seeds: list[int], matcher, graphs: Path) -> None:
    from kiterunner.evaluation.retrieval import best_match_scores
    from kiterunner.navigation.route import DEFAULT_MIN_MATCH_SCORE

    present, absent = [], []
    for kind in kinds:
        for seed in seeds:
            p, a = best_match_scores(kind, seed, matcher, graphs)
            present += p.tolist()
            absent += a.tolist()
            print(f"{kind}_s{seed:04d}: present min {p.min():.3f}, absent max {a.max():.3f}", flush=True)
    present, absent = np.array(present), np.array(absent)
    t = DEFAULT_MIN_MATCH_SCORE
    result = {"mode": "calibrate", "present": len(present), "absent": len(absent),
              "present_min": float(present.min()), "present_p5": float(np.percentile(present, 5)),
              "absent_max": float(absent.max()), "absent_p50": float(np.median(absent)), "threshold": t,
              "present_refused": float((present < t).mean()), "absent_refused": float((absent < t).mean())}
    print(f"threshold {t}: refuses {100 * result['present_refused']:.1f}% of present landmarks and "
          f"{100 * result['absent_refused']:.1f}% of absent ones")
    print(json.dumps(result))


def main() -> None:
    from kiterunner.data.collect import parse_seed_range
    from kiterunner.evaluation.retrieval import (ParkResult, prepare_park, score_retrieval, score_route_retrieval,
                                                 score_routes, synthetic_planning_ms)
    from kiterunner.graph.route import SCORES, RouteConfig
    from kiterunner.language.factory import load_matcher

    defaults = RouteConfig()
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tune", action="store_true", help="sweep the route scoring on training parks (seeds < 1000)")
    p.add_argument("--calibrate", action="store_true",
                   help="the no-match threshold's calibration on training parks (seeds < 1000)")
    p.add_argument("--seeds", help="park seeds (default 1000-1003; with --tune 900-903, --calibrate 900-901)")
    p.add_argument("--kinds", nargs="+", default=["structured", "unstructured"])
    p.add_argument("--matcher", help="kite matcher folder (default: the shipped weights)")
    p.add_argument("--graphs", help="folder caching the exploration graphs (default: a temporary folder)")
    p.add_argument("--routes", type=int, help="instructions per park (default 20; with --tune 40)")
    p.add_argument("--beta", type=float, default=defaults.beta)
    p.add_argument("--scores", choices=SCORES, default=defaults.scores)
    p.add_argument("--temperature", type=float, default=defaults.temperature)
    p.add_argument("--hops", type=int, default=defaults.neighbourhood_hops, help="neighbourhood of the matching score")
    p.add_argument("--peak-weight", type=float, default=defaults.peak_weight,
                   help="share of a node's own similarity beside its neighbourhood mean")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    seeds = parse_seed_range(args.seeds or ("900-903" if args.tune else "900-901" if args.calibrate else "1000-1003"))
    routes = args.routes or (40 if args.tune else 20)
    if args.calibrate:
        if max(seeds) >= 1000:
            raise SystemExit("calibrate only on training parks: seeds < 1000")
        calibrate(args.kinds, seeds, load_matcher("kite", args.matcher), Path(args.graphs) if args.graphs else
                  Path(tempfile.mkdtemp(prefix="vlp-graphs-")))
        return
    if args.tune and max(seeds) >= 1000:
        raise SystemExit("tune only on training parks: seeds < 1000 (900-999 are kept out of the matcher's views)")
    if not args.tune and min(seeds) < 1000:
        raise SystemExit("report only on held-out parks: seeds >= 1000")
    matcher = load_matcher("kite", args.matcher)
    graphs = Path(args.graphs) if args.graphs else Path(tempfile.mkdtemp(prefix="vlp-graphs-"))
    graphs.mkdir(parents=True, exist_ok=True)
    cases = [prepare_park(kind, seed, matcher, graphs, routes=routes) for kind in args.kinds for seed in seeds]
    if args.tune:
        result = tune(cases, routes)
        print(json.dumps({**result, "matcher": matcher.matcher_id}))
        return

    route_config = RouteConfig(beta=args.beta, scores=args.scores, temperature=args.temperature,
                               neighbourhood_hops=args.hops, peak_weight=args.peak_weight)
    rows = []
    for case in cases:
        r = ParkResult(park=case.park, nodes=len(case.positions))
        r.retrieval, r.failures = score_retrieval(case)
        r.routes, r.matched_routes, r.plan_ms = score_routes(case, route_config)
        r.retrieval["route_scores"] = score_route_retrieval(case, route_config)
        rows.append(r)
        print(f"{r.park:20s} nodes {r.nodes:5d}  retrieval desc {np.mean(r.retrieval['description']):.2f} "
              f"syn {np.mean(r.retrieval['synonym']):.2f}  routes {np.mean(r.routes):.2f}", flush=True)

    def pooled(kind: str | None, get) -> float:
        return float(np.mean([x for r in rows if kind is None or r.park.startswith(kind + "_") for x in get(r)]))

    plan_5000, plan_5000_first = synthetic_planning_ms(5000, 5, route_config)
    result = {
        "parks": [r.park for r in rows], "matcher": matcher.matcher_id, "beta": args.beta, "scores": args.scores,
        "temperature": args.temperature if args.scores == "softmax" else None, "hops": args.hops,
        "peak_weight": args.peak_weight,
        "retrieval_top1_10m": pooled(None, lambda r: r.retrieval["description"]),
        "retrieval_top1_10m_synonym": pooled(None, lambda r: r.retrieval["synonym"]),
        "retrieval_by_kind": {k: pooled(k, lambda r: r.retrieval["description"]) for k in args.kinds},
        "retrieval_top1_10m_route_scores": pooled(None, lambda r: r.retrieval["route_scores"]),
        "landmark_queries": sum(len(r.retrieval["description"]) for r in rows),
        "route_order_success": pooled(None, lambda r: r.routes),
        "route_order_by_kind": {k: pooled(k, lambda r: r.routes) for k in args.kinds},
        "route_matched_nodes_success": pooled(None, lambda r: r.matched_routes),
        "routes": sum(len(r.routes) for r in rows),
        "plan_park_graph_ms": float(np.median([t for r in rows for t in r.plan_ms])), "plan_5000_ms": plan_5000,
        "plan_5000_first_query_ms": plan_5000_first,
    }
    print()
    print(f"{'metric':34s} {'value':>8s} {'target':>8s}")
    for name, target in TARGETS.items():
        ok = result[name] <= target if name.endswith("_ms") else result[name] >= target
        print(f"{name:34s} {result[name]:8.3f} {target:8.3f} {'ok' if ok else 'BELOW TARGET'}")
    for kind in args.kinds:
        print(f"{'  retrieval ' + kind:34s} {result['retrieval_by_kind'][kind]:8.3f}")
        print(f"{'  route order ' + kind:34s} {result['route_order_by_kind'][kind]:8.3f}")
    for name in ("retrieval_top1_10m_synonym", "retrieval_top1_10m_route_scores", "route_matched_nodes_success",
                 "plan_park_graph_ms", "plan_5000_first_query_ms"):
        print(f"{name:34s} {result[name]:8.3f}")
    for r in rows:
        for f in r.failures:
            print("  miss:", f)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
