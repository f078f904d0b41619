"""The navigation harness (`kiterunner eval`): closed-loop trials of registered policies in held-out parks, measured
as in the paper (Section IV): intervention count IC, path efficiency PE, execution time ET, plus success and SPL.

Per park (cached under OUT/parks/<kind>_sNNNN/): the park, its UAV orthophoto and an exploration graph (both made by
`explore_park`, so the graph's node positions are GPS fixes), and tasks (`evaluation.tasks.make_tasks`: 3-5 of the
park's landmarks in order, worded in varied natural language, about 405 m / 430 m of ground-truth optimal path).
Trial i of a method drives task i mod tasks from the task's start, with its own sensor-noise seed and start time
(where the pedestrians and vehicles are); the same i is the same situation for every method (paired trials).

A trial runs at the robot's 10 Hz control rate; the camera runs at `camera_hz`. Ground truth (pose, collisions) is
read here and only here: the policy is given `Observation`s. Interventions (`evaluation.metrics`): a collision,
leaving the route corridor, or no progress along the route puts the robot back on the route and counts one. A trial
ends when the policy says it has arrived, when it runs out of time (`time_factor` x the optimal time plus
`time_margin_s`) or when the interventions reach their cap. Success: every landmark reached in order (within the
task's reach of it) and stopped within reach of the last one.

Trials of one method run in lockstep in one process (`NavigationPolicy.act_batch` batches their network calls);
`workers` processes split the trials. Every finished trial is appended to OUT/trials*.jsonl at once (a line per
trial, flushed; a collision event names what was hit); a re-run skips the trials already there, and a trial that
raises is recorded as crashed with its reason while the others go on.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from kiterunner.catalogue import KINDS
from kiterunner.errors import ConfigError
from kiterunner.evaluation.metrics import InterventionConfig, InterventionMonitor, path_efficiency, spl
from kiterunner.evaluation.tasks import CostToGo

HELD_OUT_MIN_SEED = 1000
TRIALS_GLOB = "trials*.jsonl"
PATH_EVERY_S = 1.0  # driven positions kept in a record every this many seconds
REFERENCE_SPEED_M_S = 1.0  # the time limit counts the optimal path at this speed


@dataclass(frozen=True)
class HarnessConfig:
    kind: str = "structured"
    park_seed: int = 1000
    size_m: float = 200.0
    methods: tuple[str, ...] = ("kiterunner", "lp-only", "gp-only")
    trials: int = 20
    tasks: int = 4
    task_length_m: float | None = None  # None: the paper's 405 m (structured) / 430 m (unstructured)
    # A landmark counts as visited within this of its centre: graph nodes lie on lanes 8 m apart, GPS is off by
    # about 1.5 m per axis, and the VLP's own retrieval counts a node within 10 m of a landmark as a match.
    reach_m: float = 8.0
    camera_hz: float = 5.0
    # Pedestrians and vehicles wait while the robot is in their way (world.sim), as people and drivers do; False:
    # they walk and drive their loops blind, into a standing robot too (what the runs before commit 3cf6a86
    # measured).
    agents_yield: bool = True
    time_factor: float = 3.0
    time_margin_s: float = 120.0
    interventions: InterventionConfig = field(default_factory=InterventionConfig)
    workers: int = 1
    allow_training_seeds: bool = False  # only tests on tiny parks may set this
    policy: dict = field(default_factory=dict)  # config overrides given to every method

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if not isinstance(self.park_seed, int) or self.park_seed < 0:
            raise ConfigError(f"park seed must be a non-negative integer, got {self.park_seed!r}")
        if self.park_seed < HELD_OUT_MIN_SEED and not self.allow_training_seeds:
            raise ConfigError(f"park seed {self.park_seed} is a training seed (0-999): navigation results are "
                              f"measured on held-out parks, seeds >= {HELD_OUT_MIN_SEED}")
        object.__setattr__(self, "methods", tuple(self.methods))
        if not self.methods:
            raise ConfigError("give at least one method")
        from kiterunner.navigation.registry import parse_method

        for method in self.methods:
            parse_method(method)  # an unknown name or a malformed spec raises, naming it
        if len(set(self.methods)) != len(self.methods):
            raise ConfigError(f"a method is given twice in {list(self.methods)}")
        for name in ("trials", "tasks", "workers"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"{name} must be a positive integer, got {v!r}")
        for name in ("size_m", "reach_m", "camera_hz", "time_factor", "time_margin_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a positive number, got {v!r}")
        if not isinstance(self.agents_yield, bool):
            raise ConfigError(f"agents_yield must be true or false, got {self.agents_yield!r}")
        if isinstance(self.interventions, dict):
            object.__setattr__(self, "interventions", InterventionConfig(**self.interventions))

    @property
    def park_name(self) -> str:
        return f"{self.kind}_s{self.park_seed:04d}"


# ----------------------------------------------------------------------------- the park's assets


@dataclass
class ParkAssets:
    folder: Path
    graph_dir: Path
    orthophoto: Path
    tasks: list  # TaskSpec


def prepare_park(cfg: HarnessConfig, out: Path, *, progress: bool = True) -> ParkAssets:
    """The park's exploration graph, orthophoto and tasks under out/parks/<park>/, made once and reused."""
    from kiterunner.data.exploration import explore_park
    from kiterunner.evaluation.tasks import TaskConfig, make_tasks, task_from_json, task_to_json
    from kiterunner.outputs import atomic_write_bytes
    from kiterunner.world import ParkConfig, generate_park, traversability_map

    folder = out / "parks" / cfg.park_name
    graph_dir = folder / "graph"
    park_cfg = ParkConfig(kind=cfg.kind, seed=cfg.park_seed, size_m=cfg.size_m)
    if not (graph_dir / "graph.json").is_file():
        explore_park(park_cfg, graph_dir, progress=progress)
    tasks_file = folder / "tasks.json"
    task_cfg = TaskConfig(tasks=cfg.tasks, target_length_m=cfg.task_length_m, reach_m=cfg.reach_m)
    want = {"task_config": _jsonable(asdict(task_cfg)), "park": asdict(park_cfg)}
    tasks = None
    if tasks_file.is_file():
        saved = json.loads(tasks_file.read_text())
        if {k: saved.get(k) for k in want} == want:
            tasks = [task_from_json(t) for t in saved["tasks"]]
    if tasks is None:
        park = generate_park(park_cfg)
        tasks = make_tasks(park, traversability_map(park), task_cfg, seed=cfg.park_seed)
        atomic_write_bytes(tasks_file, json.dumps({**want, "tasks": [task_to_json(t) for t in tasks]}).encode())
    return ParkAssets(folder, graph_dir, graph_dir / "ortho.tif", tasks)


def _jsonable(d):
    return json.loads(json.dumps(d, default=list))


# ----------------------------------------------------------------------------- records on disk


def trial_key(method: str, kind: str, park_seed: int, task: int, trial: int) -> str:
    return f"{method}/{kind}/{park_seed}/{task}/{trial}"


def read_records(out: Path) -> list[dict]:
    """Every complete trial record under out (trials*.jsonl); a line cut short by a kill is ignored."""
    records, seen = [], set()
    for path in sorted(Path(out).glob(TRIALS_GLOB)):
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            key = trial_key(rec["method"], rec["kind"], rec["park_seed"], rec["task"], rec["trial"])
            if key not in seen:
                seen.add(key)
                records.append(rec)
    return records


class RecordWriter:
    """Appends one JSON line per finished trial and flushes it to disk at once."""

    def __init__(self, path: Path) -> None:
        self.path = path
        if path.exists() and path.stat().st_size and not path.read_bytes().endswith(b"\n"):
            with open(path, "ab") as f:  # a kill mid-line left a fragment: end it so the next record stands alone
                f.write(b"\n")

    def write(self, record: dict) -> None:
        line = json.dumps(record, allow_nan=False) + "\n"
        with open(self.path, "a", encoding="utf-8") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())


# ----------------------------------------------------------------------------- trials


@dataclass
class _Trial:
    method: str
    index: int
    task: object
    env: object
    policy: object
    monitor: InterventionMonitor | None
    t_start: float
    time_limit_s: float
    obs: dict | None = None
    reached: int = 0
    carried_m: float = 0.0  # how far interventions moved the robot (they put it back on the route, ahead)
    path: list = field(default_factory=list)
    last_path_t: float = -math.inf
    events: list = field(default_factory=list)
    done: bool = False
    frames: list | None = None  # drive pictures, when asked for


def trial_seed(kind: str, park_seed: int, trial: int) -> int:
    return int(np.random.SeedSequence([park_seed, trial, KINDS.index(kind)]).generate_state(1)[0])


START_WAIT_STEP_S = 1.0
START_WAIT_MAX_S = 120.0


def free_start_time(sim, x: float, y: float, t0: float) -> float:
    """The first time from t0 on (in steps of START_WAIT_STEP_S, at most START_WAIT_MAX_S later) at which a robot at
    (x, y) touches nothing: a trial's random start time can put a vehicle or a pedestrian on the start, and the
    trial then starts once it has passed (a start still blocked after the wait is reported by the reset)."""
    t = t0
    while sim.collides(x, y, t) is not None and t - t0 < START_WAIT_MAX_S:
        t += START_WAIT_STEP_S
    return t


def run_trials(cfg: HarnessConfig, assets: ParkAssets, method: str, trials: Sequence[int], *,
               writer: RecordWriter | None = None, record_frames: bool = False, progress: bool = True) -> list[dict]:
    """Run `trials` (indices) of one method in lockstep; returns their records (also written as they finish). With
    record_frames, each record also carries "frames", the `DriveFrame` of every control step (for pictures)."""
    from tqdm import tqdm

    from kiterunner.navigation import NavigationTask, Observation, make_policy
    from kiterunner.world import ParkConfig, ParkEnv, generate_park, traversability_map

    wall_start = time.perf_counter()
    group = f"{method}:{','.join(str(i) for i in trials)}"  # the lockstep group, to total its wall time
    park = generate_park(ParkConfig(kind=cfg.kind, seed=cfg.park_seed, size_m=cfg.size_m))
    tmap = traversability_map(park)
    live: list[_Trial] = []
    records: list[dict] = []
    for i in trials:
        spec = assets.tasks[i % len(assets.tasks)]
        seed = trial_seed(cfg.kind, cfg.park_seed, i)
        env = ParkEnv(park=park, traversability=tmap, action_mode="waypoint", camera_hz=cfg.camera_hz,
                      max_steps=10 ** 9, agents_yield=cfg.agents_yield)
        rng = np.random.default_rng(seed)
        t0 = free_start_time(env.sim, spec.start[0], spec.start[1], float(rng.uniform(0.0, 600.0)))
        limit = cfg.time_factor * spec.optimal.length_m / REFERENCE_SPEED_M_S + cfg.time_margin_s
        trial = _Trial(method, i, spec, env, None, None, t0, limit, frames=[] if record_frames else None)
        cost = CostToGo(tmap, spec, cfg.reach_m)
        # Deviation is measured against what is left of the task: the next landmark is the one not yet reached.
        trial.monitor = InterventionMonitor(
            spec.optimal.points, cfg.interventions,
            is_free=lambda x, y, e=env: bool(e.traversability.is_free(x, y)) and e.sim.collides(x, y, e.sim.time) is None,
            cost_to_go=lambda x, y, c=cost, t=trial: c(x, y, t.reached))
        try:
            obs, _ = env.reset(seed=seed, options={"start": spec.start, "time": t0})
            trial.obs = obs
            trial.policy = make_policy(method, seed=seed, **cfg.policy)
            trial.policy.reset(NavigationTask(spec.instruction, assets.graph_dir, assets.orthophoto))
        except Exception as exc:  # noqa: BLE001 - a trial that cannot start is recorded, the others go on
            records.append(_finish(cfg, trial, writer, crashed=exc, wall_start=wall_start, group=group))
            continue
        trial.path.append(list(spec.start[:2]))
        live.append(trial)
    steps = int(max((t.time_limit_s for t in live), default=0) / 0.1) + 1
    bar = tqdm(total=len(live), desc=f"{method} {cfg.park_name}", unit="trial", disable=not progress)
    step = 0
    while live:
        step += 1
        policies = [t.policy for t in live]
        obs = [Observation.from_env(t.obs) for t in live]
        try:
            actions = type(policies[0]).act_batch(policies, obs)
        except Exception:  # noqa: BLE001 - find which trial failed by asking each alone
            actions = []
            for t, o in zip(live, obs):
                try:
                    actions.append(t.policy.act(o))
                except Exception as exc:  # noqa: BLE001
                    actions.append(exc)
        still = []
        for t, action in zip(live, actions):
            try:
                if isinstance(action, Exception):
                    raise action
                finished = _advance(cfg, t, action)
            except Exception as exc:  # noqa: BLE001
                records.append(_finish(cfg, t, writer, crashed=exc, wall_start=wall_start, group=group))
                bar.update(1)
                continue
            if finished:
                records.append(_finish(cfg, t, writer, wall_start=wall_start, group=group))
                bar.update(1)
            else:
                still.append(t)
        live = still
        if live and step % 100 == 0:
            bar.set_postfix(sim_s=f"{live[0].env.sim.time - live[0].t_start:.0f}",
                            ic=",".join(str(t.monitor.count) for t in live[:8]), refresh=True)
        if step > steps + 10:  # the time limit ends every trial before this; a guard against a stuck clock
            for t in live:
                records.append(_finish(cfg, t, writer, crashed=RuntimeError("the trial clock did not advance"),
                                       wall_start=wall_start, group=group))
            live = []
    bar.close()
    return records


def _advance(cfg: HarnessConfig, t: _Trial, action) -> bool:
    """Apply one action; True when the trial is over."""
    env, spec = t.env, t.task
    if action.done:
        t.done = True
        return True
    obs, _, _, _, info = env.step(np.asarray(action.waypoint, dtype=np.float64))
    t.obs = obs
    now = env.sim.time
    x, y, yaw = info["pose"]
    # Landmarks in order (ground truth): the next one counts when the robot comes within reach of it.
    if t.reached < len(spec.landmark_xy):
        lx, ly = spec.landmark_xy[t.reached]
        if math.hypot(x - lx, y - ly) <= cfg.reach_m:
            t.reached += 1
            t.monitor.restart_deviation()
    ev = t.monitor.step(now - t.t_start, x, y, bool(info["collision"]))
    if ev is not None:
        rx, ry, ryaw = ev.reset_pose
        if ev.reset_free:  # else no free place on the route near it: the robot is left where it is
            t.carried_m += math.hypot(rx - x, ry - y)
            env.teleport(rx, ry, ryaw)
        event = {"t": round(now - t.t_start, 2), "kind": ev.kind, "x": round(x, 2), "y": round(y, 2)}
        if ev.kind == "collision":  # what was hit: "static", "pedestrian", "vehicle", "terrain" or "boundary"
            event["with"] = info["collided_with"]
        t.events.append(event)
        # Carried past a landmark's approach point on the route, the robot has passed that landmark.
        passed = np.cumsum(spec.optimal.leg_lengths)
        while t.reached < len(spec.landmark_xy) - 1 and ev.reset_s >= passed[t.reached]:
            t.reached += 1
        t.monitor.restart_deviation()
    if now - t.last_path_t >= PATH_EVERY_S:
        t.path.append([round(x, 2), round(y, 2)])
        t.last_path_t = now
    if t.frames is not None:
        t.frames.append(_frame(obs, info, action, ev))
    return t.monitor.exhausted or now - t.t_start >= t.time_limit_s


def _frame(obs, info, action, ev):
    from kiterunner.evaluation.drive_viz import DriveFrame

    return DriveFrame(rgb=np.asarray(obs["rgb"]), pose=tuple(info["pose"]), candidates=action.info.get("candidates"),
                      chosen=action.info.get("chosen"), intervention=None if ev is None else ev.kind,
                      status=action.info.get("status"))


def _finish(cfg: HarnessConfig, t: _Trial, writer: RecordWriter | None, crashed: BaseException | None = None,
            wall_start: float | None = None, group: str | None = None) -> dict:
    spec, env = t.task, t.env
    sim = env.sim
    x, y, _ = (sim.state.x, sim.state.y, sim.state.yaw)
    lx, ly = spec.landmark_xy[-1]
    at_goal = math.hypot(x - lx, y - ly) <= cfg.reach_m
    success = crashed is None and t.done and t.reached == len(spec.landmark_xy) and at_goal
    # The path the trial covered: what it drove plus what the interventions carried it (without the carrying, a
    # robot put back ahead on the route would be credited with route it never drove).
    driven = float(sim.odometer_m) + t.carried_m
    optimal = float(spec.optimal.length_m)
    policy = t.policy
    compute = getattr(policy, "compute_ms", None) or []
    record = {
        "method": t.method, "kind": cfg.kind, "park_seed": cfg.park_seed, "task": int(spec.index), "trial": t.index,
        "agents_yield": bool(sim.agents_yield), "status": "ok" if crashed is None else "crashed",
        "reason": None if crashed is None else f"{type(crashed).__name__}: {crashed}",
        "success": bool(success), "interventions": int(t.monitor.count), "collisions": int(sim.collisions),
        "path_length_m": round(driven, 3), "carried_m": round(t.carried_m, 2), "optimal_length_m": round(optimal, 3),
        "pe": round(path_efficiency(driven, optimal), 4) if driven > 0 else None,
        "spl": round(spl(success, optimal, driven), 4),
        "execution_time_s": round(sim.time - t.t_start, 2), "landmarks": len(spec.landmark_xy),
        "landmarks_reached": int(t.reached), "stopped_at_goal": bool(t.done and at_goal),
        "stop_distance_m": round(math.hypot(x - lx, y - ly), 2),  # from the last landmark, to judge other radii
        "ended": ("crashed" if crashed is not None else "arrived" if t.done else
                  "intervention cap" if t.monitor.exhausted else "time limit"),
        "compute_ms_per_cycle": round(float(np.median(compute)), 2) if compute else None,
        "planning_cycles": len(compute), "instruction": spec.instruction,
        "path": t.path + [[round(x, 2), round(y, 2)]], "intervention_events": t.events,
        "policy_status": list(policy.status())[:50] if policy is not None else [],
        # Wall time from the start of this trial's lockstep group to its end (the group shares the machine).
        "group_wall_s": None if wall_start is None else round(time.perf_counter() - wall_start, 1),
        "group": group,
    }
    if crashed is not None:
        record["traceback"] = "".join(traceback.format_exception(crashed))[-2000:]
    if writer is not None:
        writer.write(record)
    if t.frames is not None:
        record["frames"] = t.frames  # pictures of the drive: kept in memory, never written to the JSONL
    t.env.close()
    return record


# ----------------------------------------------------------------------------- the run


def pending_trials(cfg: HarnessConfig, done: Sequence[dict]) -> dict[str, list[int]]:
    """method -> the trial indices not yet recorded."""
    have = {trial_key(r["method"], r["kind"], r["park_seed"], r["task"], r["trial"]) for r in done}
    out = {}
    for m in cfg.methods:
        todo = [i for i in range(cfg.trials) if trial_key(m, cfg.kind, cfg.park_seed, i % cfg.tasks, i) not in have]
        if todo:
            out[m] = todo
    return out


def _exit_with_parent(parent: int, period_s: float = 2.0) -> None:
    """End this worker process once its parent is gone (a killed `kiterunner eval` takes its workers with it;
    the records they wrote stay, and a re-run resumes)."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period_s)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


def _worker(args) -> int:
    cfg, out, method, trials, shard, parent = args
    import torch

    _exit_with_parent(parent)
    torch.set_num_threads(1)
    assets = prepare_park(cfg, out, progress=False)
    run_trials(cfg, assets, method, trials, writer=RecordWriter(out / f"trials.{shard}.jsonl"), progress=False)
    return len(trials)


def _ray_group(cfg: HarnessConfig, out: str, method: str, trials: list[int]) -> list[dict]:
    """One lockstep group on a Ray worker: the park's assets are made where it runs (deterministically, so a machine
    without the driver's folder builds the same ones), and the records go back to the driver, which writes them."""
    import torch

    torch.set_num_threads(1)
    return run_trials(cfg, prepare_park(cfg, Path(out), progress=False), method, trials, progress=False)


def _run_on_ray(jobs: list, address: str, writer: RecordWriter, progress: bool) -> None:
    try:
        import ray
    except ImportError:
        raise ConfigError("--ray-address needs Ray: pip install 'kiterunner[ray]'") from None
    from tqdm import tqdm

    started = not ray.is_initialized()
    if started:
        ray.init(address=None if address == "local" else address, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(_ray_group)
        pending = [remote.remote(cfg, str(out), method, part) for cfg, out, method, part, _ in jobs]
        with tqdm(total=sum(len(j[3]) for j in jobs), desc="eval (ray)", unit="trial", disable=not progress) as bar:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for record in ray.get(done[0]):
                    writer.write(record)
                    bar.update(1)
    finally:
        if started:
            ray.shutdown()


def run_evaluation(cfg: HarnessConfig, out: str | Path, *, ray_address: str | None = None,
                   progress: bool = True) -> list[dict]:
    """Every trial of every method of the config into `out` (resuming), then tables and figures; returns the
    records of this park. With `ray_address` ("local" starts a Ray instance on this machine, "auto" joins the
    running cluster, else its address) the lockstep groups run as Ray tasks, `workers` groups per method."""
    from kiterunner.outputs import prepare_output_dir

    out = prepare_output_dir(out, "navigation eval")
    assets = prepare_park(cfg, out, progress=progress)
    done = read_records(out)
    other = sorted({bool(r.get("agents_yield", False)) for r in done} - {cfg.agents_yield})
    if other:  # trials in another world cannot be paired with these
        raise ConfigError(f"{out} holds trials run with agents_yield={other[0]} (this run: {cfg.agents_yield}); "
                          "resume it with the same setting or choose another folder")
    todo = pending_trials(cfg, done)
    # Each method's trials split into `workers` lockstep groups (every k-th trial), one process or Ray task each.
    jobs = [(cfg, out, m, trials[k::cfg.workers], f"{m}.{k}") for m, trials in todo.items()
            for k in range(cfg.workers) if trials[k::cfg.workers]]
    if ray_address is not None and jobs:
        _run_on_ray(jobs, ray_address, RecordWriter(out / "trials.jsonl"), progress)
    elif cfg.workers == 1:
        import torch

        torch.set_num_threads(1)
        writer = RecordWriter(out / "trials.jsonl")
        for method, trials in todo.items():
            run_trials(cfg, assets, method, trials, writer=writer, progress=progress)
    elif jobs:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(cfg.workers) as pool:
            from tqdm import tqdm

            with tqdm(total=sum(len(j[3]) for j in jobs), desc=f"eval {cfg.park_name}", unit="trial",
                      disable=not progress) as bar:
                for n in pool.imap_unordered(_worker, [(*job, os.getpid()) for job in jobs]):
                    bar.update(n)
    records = [r for r in read_records(out) if r["kind"] == cfg.kind and r["park_seed"] == cfg.park_seed]
    write_outputs(out, records, cfg.methods, assets)
    return records


def write_outputs(out: Path, records: list[dict], methods: Sequence[str], assets: ParkAssets | None = None) -> list[Path]:
    """Tables (Markdown, CSV), summary.json, box plots and the driven paths of each park on its orthophoto."""
    from kiterunner.evaluation.figures import box_plots, paths_on_map
    from kiterunner.evaluation.tables import summarise, write_tables

    reference = methods[0] if "kiterunner" not in methods else "kiterunner"
    summary = summarise(records, reference=reference)
    written = write_tables(summary, out, list(methods))
    written.append(box_plots(records, out / "box_plots.png", list(methods)))
    if assets is not None:
        from kiterunner.geo import read_geotiff

        raster = read_geotiff(assets.orthophoto, bands=3)
        rgb = np.moveaxis(raster.data[:3], 0, -1)
        extent = float(raster.cols * raster.resolution_m)
        for spec in assets.tasks:
            mine = [r for r in records if r["task"] == spec.index]
            if not mine:
                continue
            paths = {m: [np.asarray(r["path"]) for r in mine if r["method"] == m] for m in methods}
            stops = [(float(x), float(y), p) for (x, y), p in zip(spec.landmark_xy, spec.phrases)]  # numbered there
            crosses = [(e["x"], e["y"]) for r in mine for e in r["intervention_events"]]
            written.append(paths_on_map(rgb, extent, out / f"paths_task{spec.index}.png", reference=spec.optimal.points,
                                        paths={m: p for m, p in paths.items() if p}, landmarks=stops,
                                        interventions=crosses, start=spec.start))
    return written


def summary_line(records: list[dict]) -> dict:
    """Per method: mean IC, PE, ET and the success rate (the JSON line a benchmark prints)."""
    out = {}
    for m in sorted({r["method"] for r in records}):
        rs = [r for r in records if r["method"] == m]
        pe = [r["pe"] for r in rs if r["pe"] is not None]
        out[m] = {"trials": len(rs), "ic": float(np.mean([r["interventions"] for r in rs])),
                  "pe": float(np.mean(pe)) if pe else None,
                  "et_s": float(np.mean([r["execution_time_s"] for r in rs])),
                  "success": float(np.mean([r["success"] for r in rs])),
                  "crashed": sum(r["status"] == "crashed" for r in rs)}
    return out


__all__ = ["HarnessConfig", "ParkAssets", "prepare_park", "run_trials", "run_evaluation", "read_records",
           "RecordWriter", "write_outputs", "summary_line"]
