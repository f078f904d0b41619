"""Subcommands: `graph build|draw`, `route`, and the image-text matcher's `matcher views|train`."""

from __future__ import annotations

import argparse
import time

from kiterunner.catalogue import KINDS


def _cmd_graph_build(args: argparse.Namespace) -> None:
    from kiterunner.errors import ConfigError
    from kiterunner.graph.build import GraphBuildConfig, build_from_visualnav
    from kiterunner.outputs import check_output_file

    if (args.data is None) == (args.kind is None):
        raise ConfigError("give either --data DIR (a visualnav dataset with GPS) or --kind K --seed N (a simulated park)")
    if args.png:
        check_output_file(args.png, overwrite=True, option="--png")
    if args.data is not None:
        cfg = GraphBuildConfig(node_spacing_m=args.node_spacing, merge_radius_m=args.merge_radius,
                               proximity_radius_m=args.proximity_radius)
        graph = build_from_visualnav(args.data, args.out, cfg)
    else:
        from kiterunner.data.exploration import ExplorationConfig, explore_park
        from kiterunner.world import ParkConfig

        if args.seed is None:
            raise ConfigError("--kind needs --seed")
        ecfg = ExplorationConfig(node_spacing_m=args.node_spacing)
        bcfg = GraphBuildConfig(node_spacing_m=args.node_spacing, merge_radius_m=args.merge_radius,
                                proximity_radius_m=args.proximity_radius, images_per_node=ecfg.views)
        graph = explore_park(ParkConfig(kind=args.kind, seed=args.seed, size_m=args.size), args.out, ecfg, bcfg)
    n_img = sum(len(graph.node(i).images) for i in range(len(graph)))
    print(f"graph in {graph.folder}: {len(graph)} nodes, {graph.nx.number_of_edges()} edges, {n_img} images, "
          f"EPSG:{graph.crs_epsg}")
    if args.png:
        from kiterunner.graph.draw import draw_graph, orthophoto_path

        print(f"drawn on the orthophoto: {draw_graph(graph, orthophoto_path(graph, args.ortho), args.png)}")


def _cmd_graph_draw(args: argparse.Namespace) -> None:
    from kiterunner.graph.draw import draw_graph, orthophoto_path
    from kiterunner.graph.graph import TopologicalGraph
    from kiterunner.outputs import check_output_file

    check_output_file(args.png, overwrite=True, option="--png")
    graph = TopologicalGraph.load(args.graph)
    print(draw_graph(graph, orthophoto_path(graph, args.ortho), args.png))


def _cmd_route(args: argparse.Namespace) -> None:
    from kiterunner.errors import ConfigError
    from kiterunner.graph.graph import TopologicalGraph
    from kiterunner.graph.route import RouteConfig
    from kiterunner.language import make_extractor
    from kiterunner.language.factory import load_matcher
    from kiterunner.navigation.route import DEFAULT_MIN_MATCH_SCORE, plan_instruction_route
    from kiterunner.outputs import check_output_file

    if not args.instruction and not args.landmarks:
        raise ConfigError("give --instruction TEXT (or --landmarks 'a; b; c')")
    if args.png:
        check_output_file(args.png, overwrite=True, option="--png")
    graph = TopologicalGraph.load(args.graph)
    landmarks = [s.strip() for s in args.landmarks.split(";") if s.strip()] if args.landmarks else None
    matcher = load_matcher(args.matcher, args.matcher_path, model_name=args.model_name)
    start = args.start if args.start is not None else 0
    cfg = RouteConfig(**{k: v for k, v in (("beta", args.beta), ("scores", args.scores),
                                           ("temperature", args.temperature), ("neighbourhood_hops", args.hops),
                                           ("peak_weight", args.peak_weight))
                         if v is not None})
    threshold = DEFAULT_MIN_MATCH_SCORE if args.min_score is None else (None if args.min_score < 0 else args.min_score)
    t0 = time.perf_counter()
    route = plan_instruction_route(graph, args.instruction, landmarks=landmarks,
                                   extractor=None if landmarks else make_extractor(args.extractor), matcher=matcher,
                                   start=start, config=cfg, min_match_score=threshold, progress=True)
    ms = (time.perf_counter() - t0) * 1000
    plan = route.plan
    print(f"landmarks: {len(route.landmarks)} (matcher {matcher.matcher_id}, scores {cfg.scores}, "
          f"neighbourhood {cfg.neighbourhood_hops} hops, peak weight {cfg.peak_weight:g}, beta {cfg.beta:g})")
    pos = graph.positions()
    for k, (text, v, s) in enumerate(zip(route.landmarks, plan.landmark_nodes, plan.landmark_scores)):
        print(f"  {k + 1}. {text!r:40s} -> node {v:5d} at UTM ({pos[v, 0]:.1f}, {pos[v, 1]:.1f})  score {s:.3f}")
    print(f"route from node {start}: {len(plan.path)} nodes, {plan.length_m:.1f} m, Q = {plan.value:.3f} "
          f"(matched and planned in {ms:.0f} ms)")
    if args.png:
        from kiterunner.graph.draw import draw_graph, orthophoto_path

        out = draw_graph(graph, orthophoto_path(graph, args.ortho), args.png, route=plan.path,
                         landmark_nodes=plan.landmark_nodes, labels=route.landmarks)
        print(f"route drawn on the orthophoto: {out}")


def _cmd_matcher_views(args: argparse.Namespace) -> None:
    from kiterunner.data.collect import parse_seed_range
    from kiterunner.data.landmark_views import LandmarkViewsConfig, write_landmark_views

    cfg = LandmarkViewsConfig(kinds=tuple(args.kinds), seeds=parse_seed_range(args.seeds), size_m=args.size,
                              image_size=args.image_size, views_per_landmark=args.views_per_landmark,
                              background_views=args.background_views, heading_jitter_deg=args.heading_jitter,
                              max_distance_m=args.max_distance, far_views_per_landmark=args.far_views,
                              name_distance_m=args.name_distance)
    print(f"landmark views in {write_landmark_views(cfg, args.out)}")


def _cmd_matcher_train(args: argparse.Namespace) -> None:
    from kiterunner.language.matching_kite import KiteMatcherConfig
    from kiterunner.language.matching_train import TrainConfig, train_matcher

    out = train_matcher(args.data, args.out, KiteMatcherConfig(image_size=args.image_size),
                        TrainConfig(steps=args.steps, batch_size=args.batch_size, lr=args.lr, threads=args.threads,
                                    eval_every=args.eval_every))
    print(f"matcher written to {out} (load it with --matcher kite --matcher-path {out})")


def _cmd_matcher_export(args: argparse.Namespace) -> None:
    from kiterunner.language.matching_train import export_checkpoint

    print(f"matcher of the last checkpoint written to {export_checkpoint(args.data, args.out)}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add this part's subcommands to the top-level parser."""
    graph = sub.add_parser("graph", help="topological graphs of traversals").add_subparsers(dest="graph_command",
                                                                                            required=True)
    b = graph.add_parser("build", help="build a graph from a visualnav dataset with GPS, or a simulated exploration")
    b.add_argument("--data", help="visualnav dataset folder whose side files carry GPS fixes")
    b.add_argument("--kind", choices=KINDS, help="simulated park kind (with --seed): drive an exploration tour")
    b.add_argument("--seed", type=int)
    b.add_argument("--size", type=float, default=200.0, help="simulated park side in metres (default 200)")
    b.add_argument("--out", required=True, help="graph folder to write")
    b.add_argument("--node-spacing", type=float, default=None, help="metres of travel between nodes (3 for "
                   "datasets, 4 for explorations)")
    b.add_argument("--merge-radius", type=float, default=1.5)
    b.add_argument("--proximity-radius", type=float, default=4.0)
    b.add_argument("--png", help="also draw the graph on the orthophoto into this PNG")
    b.add_argument("--ortho", help="orthophoto GeoTIFF (default: the one recorded with the data)")
    b.set_defaults(func=_cmd_graph_build_defaults)
    d = graph.add_parser("draw", help="draw a graph on an orthophoto")
    d.add_argument("graph")
    d.add_argument("--ortho", help="orthophoto GeoTIFF (default: the one recorded in the graph)")
    d.add_argument("--png", required=True)
    d.set_defaults(func=_cmd_graph_draw)

    r = sub.add_parser("route", help="plan a route over a graph that visits an instruction's landmarks in order")
    r.add_argument("--graph", required=True)
    r.add_argument("--instruction", help="the instruction; landmarks are extracted from it")
    r.add_argument("--landmarks", help="explicit landmarks instead, separated by ';'")
    r.add_argument("--extractor", default="offline", help="landmark extractor (default offline)")
    r.add_argument("--start", type=int, help="start node (default 0)")
    r.add_argument("--beta", type=float, help="matching score given up per metre of route (default: RouteConfig's, "
                   "tuned on training parks)")
    r.add_argument("--scores", choices=("cosine", "zscore", "softmax"),
                   help="matching score made from the cosines S (default: RouteConfig's)")
    r.add_argument("--temperature", type=float, help="softmax temperature over the nodes (--scores softmax)")
    r.add_argument("--hops", type=int, help="average each node's S over the nodes this many edges around it "
                   "(default: RouteConfig's)")
    r.add_argument("--peak-weight", type=float, help="share of a node's own S blended with that neighbourhood mean "
                   "(default: RouteConfig's)")
    r.add_argument("--matcher", default="kite", choices=("kite", "hf-clip", "open-clip"))
    r.add_argument("--matcher-path", help="matcher weights (default: the shipped kite matcher)")
    r.add_argument("--model-name", help="open-clip model name, e.g. ViT-B-32")
    r.add_argument("--min-score", type=float, help="refuse a landmark whose best node scores below this cosine "
                   "(default: the calibrated threshold; a negative value turns the check off)")
    r.add_argument("--png", help="draw the route on the orthophoto into this PNG")
    r.add_argument("--ortho", help="orthophoto GeoTIFF (default: the one recorded in the graph)")
    r.set_defaults(func=_cmd_route)

    m = sub.add_parser("matcher", help="the project's image-text matcher").add_subparsers(dest="matcher_command",
                                                                                         required=True)
    v = m.add_parser("views", help="render landmark views with captions from training parks (resumable)")
    v.add_argument("--out", required=True)
    v.add_argument("--seeds", default="0-59", help="training park seeds (< 1000), e.g. 0-59")
    v.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    v.add_argument("--size", type=float, default=200.0)
    v.add_argument("--image-size", type=int, default=96)
    v.add_argument("--views-per-landmark", type=int, default=16, help="views looking at each landmark from near")
    v.add_argument("--max-distance", type=float, default=12.0, help="farthest of those views, metres")
    v.add_argument("--heading-jitter", type=float, default=28.0, help="degrees off the landmark those views look")
    v.add_argument("--background-views", type=int, default=80, help="views from random poses per park")
    v.add_argument("--far-views", type=int, default=0, help="views of each landmark from 16-30 m")
    v.add_argument("--name-distance", type=float, default=0.0,
                   help="a landmark names a view only within this many metres of the camera (0: any distance)")
    v.set_defaults(func=_cmd_matcher_views)
    t = m.add_parser("train", help="train the matcher's image tower on landmark views (resumable)")
    t.add_argument("--data", required=True, nargs="+", help="folder(s) written by `kiterunner matcher views`")
    t.add_argument("--out", required=True)
    t.add_argument("--steps", type=int, default=3000)
    t.add_argument("--batch-size", type=int, default=128)
    t.add_argument("--lr", type=float, default=2e-3)
    t.add_argument("--image-size", type=int, default=64, help="side the tower sees (views are resized)")
    t.add_argument("--eval-every", type=int, default=250)
    t.add_argument("--threads", type=int, default=1)
    t.set_defaults(func=_cmd_matcher_train)
    x = m.add_parser("export", help="write the matcher of an unfinished training run's last checkpoint")
    x.add_argument("--data", required=True, nargs="+", help="the landmark-views folder(s) it was trained on")
    x.add_argument("--out", required=True, help="the training folder")
    x.set_defaults(func=_cmd_matcher_export)


def _cmd_graph_build_defaults(args: argparse.Namespace) -> None:
    if args.node_spacing is None:
        args.node_spacing = 3.0 if args.data is not None else 4.0
    _cmd_graph_build(args)
