"""`kiterunner demo`: the default structured park, its UAV orthophoto, and a recorded drive through it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image
from tqdm import tqdm

from kiterunner.outputs import prepare_output_dir, save_png
from kiterunner.viz import draw_marker, draw_robot, draw_route, frame_strip, save_gif


def run_demo(out: str | Path = "runs/demo", seed: int = 0) -> dict[str, Path]:
    from kiterunner.data.expert import ExpertConfig, ScriptedExpert
    from kiterunner.geo import write_geotiff
    from kiterunner.world import ParkConfig, ParkRenderer, generate_park, traversability_map
    from kiterunner.world.traversability import terrain_blocked

    out = prepare_output_dir(out, "demo")
    steps = tqdm(total=4, desc="demo", unit="step")
    park = generate_park(ParkConfig(kind="structured", seed=seed))
    fr = park.frame
    written: dict[str, Path] = {}
    steps.update()
    with ParkRenderer(park) as renderer:
        ortho = renderer.orthophoto(0.1)
        written["orthophoto (GeoTIFF)"] = write_geotiff(out / "ortho.tif", ortho.transpose(2, 0, 1), fr.transform(0.1),
                                                       fr.crs, band_names=("red", "green", "blue"))
        written["orthophoto (PNG)"] = save_png(out / "ortho.png", ortho)
        steps.update()
        tmap = traversability_map(park)
        expert = ScriptedExpert(park, tmap, renderer, config=ExpertConfig(min_distance_m=70, max_distance_m=110,
                                                                          bump_probability=0.0),
                                terrain_blocked=terrain_blocked(park))
        traj = None
        for k in range(20):
            traj = expert.drive("demo", seed * 1000 + k)
            if traj is not None and traj.extras["reached_goal"]:
                break
        steps.update()
    if traj is None:
        raise RuntimeError("the demo could not find a drivable start and goal")
    frames = list(traj.images)
    written["first-person strip"] = save_png(out / "fpv_strip.png", frame_strip(frames, 8, 2))
    base = Image.fromarray(ortho).resize((256, 256), Image.BILINEAR)
    goal = traj.extras["goal"]
    gif_frames = []
    for i in range(0, len(frames), 3):
        m = base.copy()
        draw_route(m, traj.positions[: i + 1], park.size_m, colour=(255, 60, 60), width=2)
        draw_marker(m, goal[0], goal[1], park.size_m, (60, 220, 60), 4)
        draw_robot(m, traj.positions[i, 0], traj.positions[i, 1], traj.yaws[i], park.size_m)
        view = Image.fromarray(frames[i]).resize((256, 256), Image.NEAREST)
        canvas = Image.new("RGB", (512, 256))
        canvas.paste(view, (0, 0))
        canvas.paste(m, (256, 0))
        gif_frames.append(canvas)
    written["drive (GIF)"] = save_gif(out / "drive.gif", gif_frames, fps=6)
    route = Image.fromarray(ortho).resize((768, 768), Image.BILINEAR)
    draw_route(route, traj.positions, park.size_m, width=3)
    draw_marker(route, goal[0], goal[1], park.size_m, (60, 220, 60), 5, "goal")
    written["route on the orthophoto"] = save_png(out / "route.png", route)
    steps.update()
    steps.close()
    length = float(np.linalg.norm(np.diff(traj.positions, axis=0), axis=1).sum())
    print(f"drove {length:.0f} m in {traj.extras['timestamps'][-1]:.0f} s through structured park {seed} "
          f"({len(park.landmarks)} landmarks, {len(park.agents)} pedestrians and vehicles)")
    return written
