"""Vision-Language Processor benchmark: landmark-to-node retrieval and ordered routes on held-out parks, and route
planning time on a 5,000-node graph.

    python benchmarks/vlp.py [--seeds 1000-1001] [--kinds structured unstructured] [--matcher DIR]
                             [--graphs DIR] [--routes 20] [--beta 0.0002]

Targets (issue #5): top-1 node within 10 m of the true landmark >= 90% on parks never trained on; routes that
visit every landmark in the right order >= 90%; planning on a 5,000-node graph <= 50 ms (median).
Exploration graphs are cached in --graphs (built on first use). Prints a table and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
import torch

TARGETS = {"retrieval_top1_10m": 0.90, "route_order_success": 0.90, "plan_5000_ms": 50.0}


def main() -> None:
    from kiterunner.data.collect import parse_seed_range
    from kiterunner.evaluation.retrieval import evaluate_park, synthetic_planning_ms
    from kiterunner.graph.route import RouteConfig
    from kiterunner.language.matching import load_matcher

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="1000-1001")
    p.add_argument("--kinds", nargs="+", default=["structured", "unstructured"])
    p.add_argument("--matcher", help="kite matcher folder (default: the shipped weights)")
    p.add_argument("--graphs", help="folder caching the exploration graphs (default: a temporary folder)")
    p.add_argument("--routes", type=int, default=20, help="instructions per park")
    p.add_argument("--beta", type=float, default=0.0002)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    seeds = parse_seed_range(args.seeds)
    if min(seeds) < 1000:
        raise SystemExit("report only on held-out parks: seeds >= 1000")
    matcher = load_matcher("kite", args.matcher)
    graphs = Path(args.graphs) if args.graphs else Path(tempfile.mkdtemp(prefix="vlp-graphs-"))
    graphs.mkdir(parents=True, exist_ok=True)

    rows = []
    for kind in args.kinds:
        for seed in seeds:
            r = evaluate_park(kind, seed, matcher, graphs, routes=args.routes, route_config=RouteConfig(beta=args.beta))
            rows.append(r)
            print(f"{r.park:20s} nodes {r.nodes:5d}  retrieval desc {np.mean(r.retrieval['description']):.2f} "
                  f"syn {np.mean(r.retrieval['synonym']):.2f}  routes {np.mean(r.routes):.2f}", flush=True)
    desc = [x for r in rows for x in r.retrieval["description"]]
    syn = [x for r in rows for x in r.retrieval["synonym"]]
    by_kind = {k: float(np.mean([x for r in rows if r.park.startswith(k) for x in r.retrieval["description"]]))
               for k in args.kinds}
    routes = [x for r in rows for x in r.routes]
    matched = [x for r in rows for x in r.matched_routes]
    plan_graph_ms = float(np.median([t for r in rows for t in r.plan_ms]))
    plan_5000 = synthetic_planning_ms(5000, 5)
    result = {
        "parks": [r.park for r in rows], "matcher": matcher.matcher_id, "beta": args.beta,
        "retrieval_top1_10m": float(np.mean(desc)), "retrieval_top1_10m_synonym": float(np.mean(syn)),
        "retrieval_by_kind": by_kind, "landmark_queries": len(desc),
        "route_order_success": float(np.mean(routes)), "route_matched_nodes_success": float(np.mean(matched)),
        "routes": len(routes), "plan_park_graph_ms": plan_graph_ms, "plan_5000_ms": plan_5000,
    }
    print()
    print(f"{'metric':34s} {'value':>8s} {'target':>8s}")
    for name, target in TARGETS.items():
        ok = result[name] <= target if name.endswith("_ms") else result[name] >= target
        print(f"{name:34s} {result[name]:8.3f} {target:8.3f} {'ok' if ok else 'BELOW TARGET'}")
    for name in ("retrieval_top1_10m_synonym", "route_matched_nodes_success", "plan_park_graph_ms"):
        print(f"{name:34s} {result[name]:8.3f}")
    for r in rows:
        for f in r.failures:
            print("  miss:", f)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
