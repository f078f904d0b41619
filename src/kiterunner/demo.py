"""`kiterunner demo`: KiteRunner's three parts on the default structured park, end to end.

1. the park and its UAV orthophoto (GeoTIFF + PNG);
2. Global Planner: the traversability probability map of the orthophoto (shipped weights);
3. Vision-Language Processor: an exploration graph of the park, the instruction's landmarks, their matched nodes
   and the route that visits them in order (shipped matcher);
4. Local Planner + Global Planner: at moments of a drive along that route, the 8 diffusion candidates and the one
   the Global Planner scores best, over the camera image and the map (the paper's Fig. 2);
5. the drive as a GIF. The drive itself is the scripted expert visiting the route's landmark nodes in order:
   closing the loop with KiteRunner's own control is the navigation milestone that follows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from kiterunner.outputs import prepare_output_dir, save_png
from kiterunner.viz import draw_marker, draw_robot, draw_route, frame_strip, save_gif

INSTRUCTION = "Pass the red road post, then go to the fountain, and stop at the gate."
STEPS = ("park and orthophoto", "global planner", "exploration graph", "route", "drive", "local planner", "pictures")


def _free_near(tmap, x: float, y: float, reach: float = 4.0) -> tuple[float, float]:
    """The nearest traversable point to (x, y) on a small spiral, for graph positions that came from GPS."""
    for r in np.arange(0.0, reach, 0.25):
        for a in np.linspace(0, 2 * np.pi, max(1, int(8 * r) + 1), endpoint=False):
            px, py = x + r * np.cos(a), y + r * np.sin(a)
            if tmap.is_free(px, py):
                return float(px), float(py)
    raise RuntimeError(f"no free ground near ({x:.1f}, {y:.1f})")


def _candidates_picture(frame: np.ndarray, candidates: np.ndarray, scores: np.ndarray, ortho_patch: Image.Image,
                        patch_m: float) -> Image.Image:
    """Camera view with the candidates (the best in green) beside a top-down patch centred on the robot."""
    from kiterunner.local_planner.viz import project_ground_points

    scale = 4
    size = frame.shape[0]
    view = Image.fromarray(frame).resize((size * scale, size * scale), Image.BILINEAR)
    d = ImageDraw.Draw(view)
    best = int(np.argmax(scores))
    order = [k for k in range(len(candidates)) if k != best] + [best]
    for k in order:
        uv = project_ground_points(np.vstack([np.zeros((1, 2)), candidates[k]]), size) * scale
        pts = [tuple(p) for p in uv if np.isfinite(p).all()]
        if len(pts) > 1:
            d.line(pts, fill=(40, 230, 40) if k == best else (240, 70, 60), width=5 if k == best else 2)
    top = ortho_patch.resize((size * scale, size * scale), Image.BILINEAR)
    dt = ImageDraw.Draw(top)
    px_per_m = top.width / patch_m
    for k in order:
        # Robot at the centre facing up: x forward -> up, y left -> left.
        pts = [(top.width / 2 - y * px_per_m, top.height / 2 - x * px_per_m)
               for x, y in np.vstack([np.zeros((1, 2)), candidates[k]])]
        dt.line(pts, fill=(40, 230, 40) if k == best else (240, 70, 60), width=5 if k == best else 2)
    canvas = Image.new("RGB", (view.width * 2 + 6, view.height), (255, 255, 255))
    canvas.paste(view, (0, 0))
    canvas.paste(top, (view.width + 6, 0))
    return canvas


def _robot_up_patch(ortho: np.ndarray, res: float, size_m: float, x: float, y: float, yaw: float,
                    patch_m: float) -> Image.Image:
    """A square orthophoto patch around (x, y), rotated so that the robot's heading points up."""
    half = int(patch_m / res)
    r, c = int((size_m - y) / res), int(x / res)
    pad = np.pad(ortho, ((half, half), (half, half), (0, 0)))
    crop = Image.fromarray(pad[r:r + 2 * half, c:c + 2 * half])
    crop = crop.rotate(90.0 - np.degrees(yaw), resample=Image.BILINEAR)
    q = half // 2
    return crop.crop((q, q, 3 * q, 3 * q))


def run_demo(out: str | Path = "runs/demo", seed: int = 0, instruction: str = INSTRUCTION) -> dict[str, Path]:
    from kiterunner.data.expert import ExpertConfig, ScriptedExpert
    from kiterunner.data.exploration import ExplorationConfig, explore_park
    from kiterunner.geo import to_robot_frame, write_rgb_geotiff
    from kiterunner.global_planner import ProbabilityMap, load_planner, overlay_png, predict_geotiff, score_candidates
    from kiterunner.graph.draw import draw_graph
    from kiterunner.graph.route import plan_route
    from kiterunner.graph.similarity import similarity_matrix
    from kiterunner.language import make_extractor
    from kiterunner.language.matching import load_matcher
    from kiterunner.local_planner.cli import DEFAULT_WEIGHTS
    from kiterunner.local_planner.model import LocalPlanner
    from kiterunner.world import ParkConfig, ParkRenderer, generate_park, traversability_map
    from kiterunner.world.traversability import terrain_blocked

    out = prepare_output_dir(out, "demo")
    bar = tqdm(total=len(STEPS), desc="demo", unit="step")
    config = ParkConfig(kind="structured", seed=seed)
    park = generate_park(config)
    fr, res = park.frame, 0.1
    written: dict[str, Path] = {}
    with ParkRenderer(park) as renderer:
        ortho = renderer.orthophoto(res)
        written["orthophoto (GeoTIFF)"] = write_rgb_geotiff(out / "ortho.tif", ortho, fr, res)
        written["orthophoto (PNG)"] = save_png(out / "ortho.png", ortho)
        bar.update()

        gp_model, gp_stats = load_planner()
        prob_tif = predict_geotiff(gp_model, gp_stats, out / "ortho.tif", out / "traversability.tif", progress=False)
        written["traversability map (GeoTIFF)"] = prob_tif
        written["traversability overlay"] = overlay_png(out / "ortho.tif", prob_tif, out / "traversability.png")
        prob_map = ProbabilityMap.from_geotiff(prob_tif).in_local_frame(fr)
        bar.update()

        graph = explore_park(config, out / "graph", ExplorationConfig(lane_spacing_m=12.0), progress=False)
        bar.update()
        landmarks = make_extractor("offline").extract(instruction)
        S = similarity_matrix(graph, load_matcher("kite"), landmarks)
        plan = plan_route(graph.adjacency(), S, start=0)
        written["route on the orthophoto"] = draw_graph(graph, out / "ortho.tif", out / "route.png", route=plan.path,
                                                       landmark_nodes=plan.landmark_nodes, labels=landmarks)
        bar.update()

        tmap = traversability_map(park)
        expert = ScriptedExpert(park, tmap, renderer,
                                config=ExpertConfig(bumps_per_drive=0.0, close_passes_per_drive=0.0),
                                terrain_blocked=terrain_blocked(park))
        utm = graph.positions()
        stops = [plan.path[0], *plan.landmark_nodes]
        local = [fr.utm_to_local(*utm[v]) for v in stops]
        here = _free_near(tmap, float(local[0][0]), float(local[0][1]))
        frames, positions, yaws = [], [], []
        for k, (lx, ly) in enumerate(local[1:]):
            goal = _free_near(tmap, float(lx), float(ly))
            leg = expert.drive(f"leg{k}", seed * 100 + k, start=here, goal=goal)
            if leg is None:
                raise RuntimeError(f"the expert found no path to the node of {landmarks[k]!r}")
            frames += list(leg.images)
            positions.append(leg.positions)
            yaws.append(leg.yaws)
            here = tuple(leg.positions[-1])
        positions, yaws = np.vstack(positions), np.concatenate(yaws)
        bar.update()

    import torch

    # One thread: on a small shared machine, oversubscribed intra-op threads are many times slower.
    torch.set_num_threads(1)
    lp = LocalPlanner.from_pretrained(DEFAULT_WEIGHTS)
    cfg = lp.config
    span = cfg.context_frames * cfg.context_stride
    moments = np.linspace(span, len(frames) - 12, 4).astype(int)
    pictures = []
    for t in moments:
        context = [frames[t - cfg.context_stride * i] for i in reversed(range(cfg.context_frames))]
        k = min(10, len(frames) - 1 - t)
        rel = to_robot_frame(positions[t + k], positions[t], yaws[t])
        heading = float(yaws[t + k] - yaws[t])
        cands = lp.plan(context, frames[t + k], (float(rel[0]), float(rel[1]), heading), seed=int(t))
        goal = positions[min(len(positions) - 1, t + 30)]
        scores = score_candidates(prob_map, cands, (positions[t, 0], positions[t, 1], yaws[t]), goal)
        patch = _robot_up_patch(ortho, res, park.size_m, positions[t, 0], positions[t, 1], yaws[t], 8.0)
        pictures.append(_candidates_picture(frames[t], cands, scores, patch, 8.0))
    sheet = Image.new("RGB", (pictures[0].width, sum(p.height + 6 for p in pictures)), (255, 255, 255))
    for i, p in enumerate(pictures):
        sheet.paste(p, (0, i * (p.height + 6)))
    written["local planner candidates"] = save_png(out / "candidates.png", sheet)
    bar.update()

    written["first-person strip"] = save_png(out / "fpv_strip.png", frame_strip(frames, 8, 2))
    base = Image.fromarray(ortho).resize((256, 256), Image.BILINEAR)
    gif_frames = []
    for i in range(0, len(frames), 3):
        m = base.copy()
        draw_route(m, positions[: i + 1], park.size_m, colour=(255, 60, 60), width=2)
        for (lx, ly), name in zip(local[1:], landmarks):
            draw_marker(m, float(lx), float(ly), park.size_m, (60, 220, 60), 3)
        draw_robot(m, positions[i, 0], positions[i, 1], yaws[i], park.size_m)
        view = Image.fromarray(frames[i]).resize((256, 256), Image.NEAREST)
        canvas = Image.new("RGB", (512, 256))
        canvas.paste(view, (0, 0))
        canvas.paste(m, (256, 0))
        gif_frames.append(canvas)
    written["drive (GIF)"] = save_gif(out / "drive.gif", gif_frames, fps=6)
    bar.update()
    bar.close()
    length = float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())
    print(f"instruction: {instruction!r}")
    print(f"landmarks: {', '.join(landmarks)}; route {plan.length_m:.0f} m over {len(plan.path)} graph nodes; "
          f"drove {length:.0f} m")
    return written
