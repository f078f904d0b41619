"""`kiterunner demo`: KiteRunner driving itself through the default structured park, end to end.

1. the park's exploration drive: its topological graph (node images + GPS) and the UAV orthophoto (GeoTIFF + PNG);
2. Global Planner: the traversability probability map of the orthophoto (shipped weights);
3. Vision-Language Processor: the instruction's landmarks, their matched nodes and the route that visits them in
   order (the one instruction -> route seam the policy uses too);
4. the closed-loop drive: KiteRunner (Local Planner candidates scored on the Global Planner's map) drives from the
   start, with pedestrians and vehicles about, measured by the navigation harness (interventions, path
   efficiency against the ground-truth optimal path, execution time);
5. report.html: one self-contained page with the route, the driven path against the optimal one, a GIF of the camera
   view with the candidates (the chosen one in green), interventions marked, and the metrics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from kiterunner.outputs import prepare_output_dir, save_png

INSTRUCTION = "Pass the red road post, then go to the fountain, and stop at the gate."
STEPS = ("exploration and orthophoto", "global planner", "route", "drive", "pictures and report")


def run_demo(out: str | Path = "runs/demo", seed: int = 0, instruction: str = INSTRUCTION,
             sampler: str = "ddim") -> dict[str, Path]:
    import torch

    from kiterunner.data.exploration import ExplorationConfig, explore_park
    from kiterunner.evaluation.drive_viz import candidates_sheet, drive_gif
    from kiterunner.evaluation.figures import paths_on_map
    from kiterunner.evaluation.navigation import HarnessConfig, ParkAssets, run_trials
    from kiterunner.evaluation.report import ReportSection, write_report
    from kiterunner.evaluation.tasks import task_for_instruction
    from kiterunner.global_planner import load_planner, overlay_png, predict_geotiff
    from kiterunner.graph.draw import draw_graph
    from kiterunner.graph.graph import TopologicalGraph
    from kiterunner.language import make_extractor
    from kiterunner.navigation.route import plan_instruction_route
    from kiterunner.viz import frame_strip
    from kiterunner.world import ParkConfig, generate_park, traversability_map

    # One thread: on a small shared machine, oversubscribed intra-op threads are many times slower.
    torch.set_num_threads(1)
    out = prepare_output_dir(out, "demo")
    bar = tqdm(total=len(STEPS), desc="demo", unit="step")
    config = ParkConfig(kind="structured", seed=seed)
    park = generate_park(config)
    tmap = traversability_map(park)
    written: dict[str, Path] = {}

    graph_dir = out / "graph"
    if (graph_dir / "graph.json").is_file():
        graph = TopologicalGraph.load(graph_dir)
    else:
        graph = explore_park(config, graph_dir, ExplorationConfig(lane_spacing_m=12.0), progress=False)
    ortho_tif = graph_dir / "ortho.tif"
    from kiterunner.geo import read_geotiff

    raster = read_geotiff(ortho_tif, bands=3)
    ortho = np.ascontiguousarray(np.moveaxis(raster.data[:3], 0, -1))
    written["orthophoto (GeoTIFF)"] = ortho_tif
    written["orthophoto (PNG)"] = save_png(out / "ortho.png", ortho)
    bar.update()

    gp_model, gp_stats = load_planner()
    prob_tif = predict_geotiff(gp_model, gp_stats, ortho_tif, out / "traversability.tif", progress=False)
    written["traversability map (GeoTIFF)"] = prob_tif
    written["traversability overlay"] = overlay_png(ortho_tif, prob_tif, out / "traversability.png")
    bar.update()

    cfg = HarnessConfig(kind="structured", park_seed=seed, allow_training_seeds=True, methods=("kiterunner",),
                        trials=1, tasks=1, policy={"sampler": sampler})
    spec = task_for_instruction(park, tmap, instruction, make_extractor("offline").extract(instruction),
                                reach_m=cfg.reach_m)
    sx, sy, _ = spec.start
    e, n = park.frame.local_to_utm(sx, sy)
    route = plan_instruction_route(graph, instruction, start=graph.nearest_node(float(e), float(n)))
    written["route on the orthophoto"] = draw_graph(graph, ortho_tif, out / "route.png", route=route.path,
                                                   landmark_nodes=route.landmark_nodes, labels=route.landmarks)
    bar.update()

    assets = ParkAssets(out, graph_dir, ortho_tif, [spec])
    (record,) = run_trials(cfg, assets, "kiterunner", [0], record_frames=True, progress=False)
    frames = record.pop("frames")
    bar.update()

    extent = park.size_m
    stops = [(float(x), float(y), p) for (x, y), p in zip(spec.landmark_xy, spec.phrases)]  # paths_on_map numbers them
    written["driven path vs optimal"] = paths_on_map(
        ortho, extent, out / "paths.png", reference=spec.optimal.points, paths={"KiteRunner": [np.asarray(record["path"])]},
        landmarks=stops, interventions=[(ev["x"], ev["y"]) for ev in record["intervention_events"]], start=spec.start)
    written["drive (GIF)"] = drive_gif(frames, ortho, extent, out / "drive.gif", route=spec.optimal.points,
                                       landmarks=[(x, y, f"{k + 1}. {p}") for k, (x, y, p) in enumerate(stops)])
    written["local planner candidates"] = candidates_sheet(frames, out / "candidates.png")
    written["first-person strip"] = save_png(out / "fpv_strip.png", frame_strip([f.rgb for f in frames[::10]], 8, 2))
    metrics = {
        "success": "yes" if record["success"] else f"no ({record['ended']})",
        "interventions (IC)": str(record["interventions"]),
        "path efficiency (PE)": "-" if record["pe"] is None else f"{record['pe']:.3f}",
        "execution time (ET)": f"{record['execution_time_s']:.0f} s",
        "driven / optimal length": f"{record['path_length_m']:.0f} m / {record['optimal_length_m']:.0f} m",
        "landmarks reached in order": f"{record['landmarks_reached']} of {record['landmarks']}",
        "planning cycle (median)": f"{record['compute_ms_per_cycle']} ms ({record['planning_cycles']} cycles, "
                                   f"Local Planner {sampler.upper()})",
    }
    events = [[f"{ev['t']:.0f} s", ev["kind"], f"({ev['x']:.0f}, {ev['y']:.0f})"] for ev in record["intervention_events"]]
    sections = [
        ReportSection("The instruction", paragraphs=[
            f"“{instruction}”",
            "Landmarks extracted (offline parser): " + "; ".join(route.landmarks) + ".",
            f"Route over the exploration graph's own edges: {len(route.path)} nodes, {route.plan.length_m:.0f} m; best "
            "node scores " + ", ".join(f"{s:.2f}" for s in route.best_scores) + ". KiteRunner routes to the same "
            "landmark nodes but also over edges its traversability map vouches for, so its route (the drive below) "
            "is shorter."],
            images=[(written["route on the orthophoto"], "The exploration graph and the route over its own edges "
                                                        "(Vision-Language Processor)"),
                    (written["traversability overlay"], "The Global Planner's traversability map (red 0 to green 1)")]),
        ReportSection("The drive", metrics=metrics,
                      paragraphs=["The robot is KiteRunner itself, closed loop: each cycle the Local Planner proposes "
                                  "8 trajectories from the camera, the next subgoal image and its GPS offset; the "
                                  "Global Planner scores them on its map; the best is driven. Interventions (a "
                                  "collision, heading more than 10 m the wrong way, no progress for 30 s) put the "
                                  "robot back on the route and are counted."],
                      tables=[(["time", "intervention", "where (m)"], events)] if events else [],
                      images=[(written["driven path vs optimal"], "Driven path (colour) against the ground-truth "
                                                                   "optimal path (dashed), interventions as crosses"),
                              (written["drive (GIF)"], "Camera view with the candidates (chosen in green) and the map"),
                              (written["local planner candidates"], "Local Planner candidates at four moments")]),
        ReportSection("What the policy reported", paragraphs=record["policy_status"] or ["nothing unusual"]),
    ]
    written["report"] = write_report(out / "report.html", "KiteRunner demo", sections,
                                     subtitle=f"structured park, seed {seed}")
    bar.update()
    bar.close()
    print(f"instruction: {instruction!r}")
    print(f"landmarks: {', '.join(route.landmarks)}; route {route.plan.length_m:.0f} m over {len(route.path)} graph "
          f"nodes; drove {record['path_length_m']:.0f} m (optimal {record['optimal_length_m']:.0f} m) in "
          f"{record['execution_time_s']:.0f} s, {record['interventions']} intervention(s), "
          f"{'success' if record['success'] else 'not reached: ' + record['ended']}")
    return written
