"""Navigation tasks for the evaluation harness: instructions through 3-5 of a park's landmarks, with ground truth.

A task is a free start pose and an ordered choice of the park's landmarks, worded as a natural instruction whose
last landmark is the stop. A landmark counts as reached when the robot comes within `reach_m` of its centre. The
ground-truth route is the shortest obstacle-free path from the start that visits, in order, a free point within
reach_m of each landmark:
1. a stage-wise dynamic programme on a coarse 8-connected grid (cells free only where every fine pixel is): one
   Dijkstra run per landmark from a virtual source joined to the previous stage's cells, weighted by their
   accumulated cost (the trick of kiterunner.graph.route), then backtracking gives one approach point per landmark;
2. the exact any-angle path is planned leg by leg between the approach points (TraversabilityMap.optimal_path),
   which removes the grid's 8-connected overestimate;
3. each approach point is then slid, within reach of its landmark, to where the straight segments from the bend
   before it to the bend after it are shortest and stay free: the grid's metric, not the true one, chose it.

Tasks are drawn to match the paper's optimal-path lengths (about 405 m in the structured park, 430 m in the
unstructured one). Hundreds of draws stay cheap: each is first scored by a lower bound of its grid length (start to
the first reach disk plus disk-to-disk distances, from one distance field per landmark); draws within tolerance by
that bound get the grid programme in the order drawn (the nearest ones where none is), and only the kept draw gets
the exact path. Grid lengths are compared with the target after dividing out the 8-connected grid's mean
overestimate (about 5.5%).

The policy under test reads instructions with the offline parser, so every wording shipped here is one it parses
(`instruction_parses`; the tests check the rate over many parks).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from kiterunner.catalogue import KINDS, landmark_types
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.language import NoLandmarkError, make_extractor, normalise_phrase
from kiterunner.world.park import Park, ParkObject
from kiterunner.world.traversability import NoPathError, TraversabilityMap

# The paper's mean optimal-path length of a task, by park kind.
PAPER_LENGTH_M = {"structured": 405.0, "unstructured": 430.0}
# The mean length of an 8-connected grid path over the straight segment, over uniform directions: grid lengths are
# divided by it to estimate the any-angle length while draws are compared with the target.
_GRID_STRETCH = 8.0 * (math.sqrt(2.0) - 1.0) / math.pi
# Directions (unit vectors, just inside the circle) at which an approach point may touch its landmark's reach disk.
_RIM = (1.0 - 1e-9) * np.stack([np.cos(np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)),
                                np.sin(np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False))], axis=1)
# Draws that get the grid programme, per task (those within tolerance by their lower bound first).
_GRID_CHECKS = 12
# Wordings tried per task until one parses back to the task's landmarks.
_PHRASING_TRIES = 20


# --- the ground-truth route -----------------------------------------------------------------------------------


@dataclass
class OptimalRoute:
    """The ground-truth route from the start through one approach point per landmark, in order."""

    points: np.ndarray  # [N, 2] local metres, from the start to the last approach point
    length_m: float
    approach_points: np.ndarray  # [n, 2] the free point within reach of each landmark that the route visits
    leg_lengths: tuple[float, ...]  # start -> first approach point, then between consecutive approach points


class LandmarkRoutePlanner:
    """Ordered-landmark routes on one traversability map. The coarse grid graph is built once, and each landmark's
    reach disk (with its distance field, for the lower bound) once per (position, reach), so that the hundreds of
    candidates a task generator scores cost one Dijkstra run per landmark each, or nothing for the bound."""

    def __init__(self, tmap: TraversabilityMap, cell_m: float = 0.5) -> None:
        if not _positive(cell_m):
            raise ConfigError(f"cell_m must be a positive number of metres, got {cell_m!r}")
        self.tmap = tmap
        factor = max(1, int(round(cell_m / tmap.resolution_m)))
        self.cell_m = factor * tmap.resolution_m
        self.free = tmap._planning_free(factor)  # [R, C]: a cell is free only if all its fine pixels are
        self.graph = _grid_graph(self.free, self.cell_m)
        self._disks: dict[tuple[float, float, float], tuple[np.ndarray, np.ndarray]] = {}

    @property
    def nodes(self) -> int:
        return self.free.size

    def cell_centres(self, nodes: np.ndarray) -> np.ndarray:
        """[k, 2] local centres of grid nodes (row-major cell indices)."""
        rows, cols = np.divmod(np.asarray(nodes), self.free.shape[1])
        return np.stack([(cols + 0.5) * self.cell_m, self.tmap.frame.height_m - (rows + 0.5) * self.cell_m], axis=-1)

    def _start_node(self, start: np.ndarray) -> tuple[int, float]:
        """The grid node of a start point and the distance to its centre: its own cell when free, else the nearest
        free neighbouring cell that it sees on the fine raster."""
        R, C = self.free.shape
        r0 = math.floor((self.tmap.frame.height_m - start[1]) / self.cell_m)
        c0 = math.floor(start[0] / self.cell_m)
        if 0 <= r0 < R and 0 <= c0 < C and self.free[r0, c0]:
            node = r0 * C + c0
            return node, float(np.linalg.norm(self.cell_centres(node) - start))
        near = np.array([r * C + c for r in range(r0 - 1, r0 + 2) for c in range(c0 - 1, c0 + 2)
                         if 0 <= r < R and 0 <= c < C and self.free[r, c]], dtype=np.int64)
        centres = self.cell_centres(near).reshape(-1, 2)
        d = np.linalg.norm(centres - start, axis=1)
        for k in np.argsort(d, kind="stable"):
            if self.tmap.segment_free(start, centres[k]):
                return int(near[k]), float(d[k])
        raise NoPathError(f"start ({start[0]:.2f}, {start[1]:.2f}) is not on free ground of the route grid")

    def _disk(self, xy, reach_m: float) -> tuple[np.ndarray, np.ndarray]:
        """(free nodes whose centres lie within reach_m of xy, grid distance from them to every node)."""
        key = (float(xy[0]), float(xy[1]), float(reach_m))
        if key not in self._disks:
            x, y, reach = key
            R, C = self.free.shape
            down, cell = self.tmap.frame.height_m - y, self.cell_m  # metres from the north edge
            rr, cc = np.mgrid[max(0, math.floor((down - reach) / cell)):min(R, math.ceil((down + reach) / cell) + 1),
                              max(0, math.floor((x - reach) / cell)):min(C, math.ceil((x + reach) / cell) + 1)]
            nodes = (rr * C + cc).ravel()
            nodes = nodes[self.free.ravel()[nodes]]
            nodes = nodes[np.linalg.norm(self.cell_centres(nodes).reshape(-1, 2) - (x, y), axis=1) <= reach]
            field = (dijkstra(self.graph, directed=True, indices=nodes, min_only=True) if nodes.size
                     else np.full(self.nodes, np.inf)).astype(np.float32)  # a bound: float32 is plenty
            self._disks[key] = (nodes, field)
        return self._disks[key]

    def lower_bound(self, start, landmark_xys, reach_m: float) -> float:
        """A lower bound of the grid route length (inf when some stage cannot be reached): each leg measured
        between its two reach disks independently of the legs around it. Cheap once the disks are known."""
        node, offset = self._start_node(np.asarray(start, dtype=float).reshape(2))
        disks = [self._disk(xy, reach_m) for xy in _landmark_points(landmark_xys)]
        total = offset + disks[0][1][node]
        for (_, field), (nodes, _) in zip(disks, disks[1:]):
            total += field[nodes].min() if nodes.size else np.inf
        return float(total)

    def grid_route(self, start, landmark_xys, reach_m: float) -> tuple[np.ndarray, float]:
        """(approach points [n, 2], length) of the shortest 8-connected grid route from start through a free cell
        within reach_m of each landmark, in order. NoPathError when a landmark cannot be reached."""
        p = np.asarray(start, dtype=float).reshape(2)
        xys = _landmark_points(landmark_xys)
        node, offset = self._start_node(p)
        sources, costs = np.array([node]), np.array([offset])
        preds = []
        for j, xy in enumerate(xys):
            targets, _ = self._disk(xy, reach_m)
            dist, pred = self._stage(sources, costs)
            reached = dist[targets]
            ok = np.isfinite(reached)
            if not ok.any():
                raise NoPathError(f"landmark {j + 1} at ({xy[0]:.1f}, {xy[1]:.1f}) cannot be reached within "
                                  f"{reach_m:g} m from ({p[0]:.1f}, {p[1]:.1f})")
            sources, costs = targets[ok], reached[ok]
            preds.append(pred)
        best = int(np.argmin(costs))
        v, length = int(sources[best]), float(costs[best])
        approach = [v]
        for pred in preds[:0:-1]:  # each stage's tree leads back to the previous stage's approach cell
            while pred[v] != self.nodes:
                v = int(pred[v])
            approach.append(v)
        return self.cell_centres(np.array(approach[::-1])), length

    def _stage(self, sources: np.ndarray, costs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dijkstra from a virtual source joined to `sources` by edges of weight `costs` (+1, so that no weight is
        zero): (min over sources of cost + distance, for every node; predecessors, the virtual node is `nodes`)."""
        n, g = self.nodes, self.graph
        aug = sparse.csr_matrix((np.concatenate([g.data, costs + 1.0]), np.concatenate([g.indices, sources]),
                                 np.concatenate([g.indptr, [g.indptr[-1] + len(sources)]])), shape=(n + 1, n + 1))
        dist, pred = dijkstra(aug, directed=True, indices=n, return_predecessors=True)
        return dist[:n] - 1.0, pred

    def exact_route(self, start, landmark_xys, approach_points: np.ndarray, reach_m: float) -> OptimalRoute:
        """The any-angle path start -> approach points (from grid_route), planned leg by leg on the fine raster,
        with each approach point then slid to where it shortens the path most (see _pull)."""
        xys = _landmark_points(landmark_xys)
        stops = [np.asarray(start, dtype=float).reshape(2), *np.asarray(approach_points, dtype=float).reshape(-1, 2)]
        if len(stops) != len(xys) + 1:
            raise ConfigError(f"{len(stops) - 1} approach points for {len(xys)} landmarks")
        legs = [self.tmap.optimal_path(a, b).points for a, b in zip(stops[:-1], stops[1:])]
        for _ in range(2):  # a second pass lets a moved point serve its neighbours
            for j, xy in enumerate(xys):
                self._pull(legs, j, xy, reach_m)
        points = np.vstack([legs[0], *(leg[1:] for leg in legs[1:])])
        points = points[np.r_[True, np.any(np.diff(points, axis=0) != 0, axis=1)]]
        lengths = tuple(float(np.linalg.norm(np.diff(leg, axis=0), axis=1).sum()) for leg in legs)
        return OptimalRoute(points=points, length_m=float(sum(lengths)),
                            approach_points=np.array([leg[-1] for leg in legs]), leg_lengths=lengths)

    def _pull(self, legs: list[np.ndarray], j: int, xy: np.ndarray, reach_m: float) -> None:
        """Moves approach point j (the end of legs[j]) to the point within reach_m of its landmark that makes the
        path from the bend q before it to the bend r after it shortest while both segments stay free (approach
        points from the grid sit where its 8-connected metric, not the true one, is best)."""
        last = j + 1 == len(legs)
        q = legs[j][-2]
        r = q if last else legs[j + 1][1]  # the last point only has to be near q: the cost is then 2 |p - q|
        e = r - q
        chord = q + float(np.clip((xy - q) @ e / (e @ e), 0.0, 1.0)) * e if e @ e > 0 else q
        candidates = xy + _RIM * reach_m
        if np.linalg.norm(chord - xy) <= reach_m:  # the straight way from q to r meets the disk
            candidates = np.vstack([chord, candidates])
        costs = np.linalg.norm(candidates - q, axis=1) + np.linalg.norm(candidates - r, axis=1)
        current = float(np.linalg.norm(legs[j][-1] - q) + np.linalg.norm(legs[j][-1] - r))
        for k in np.argsort(costs, kind="stable"):
            if costs[k] >= current - 1e-9:
                return
            c = candidates[k]
            if self.tmap.segment_free(q, c) and (last or self.tmap.segment_free(c, r)):
                legs[j][-1] = c
                if not last:
                    legs[j + 1][0] = c
                return

    def route(self, start, landmark_xys, reach_m: float = 6.0) -> OptimalRoute:
        """The ground-truth route: approach points from the grid programme, then the exact path through them."""
        approach, _ = self.grid_route(start, landmark_xys, reach_m)
        return self.exact_route(start, landmark_xys, approach, reach_m)


def _positive(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


def _landmark_points(landmark_xys) -> np.ndarray:
    xys = np.asarray(landmark_xys, dtype=float).reshape(-1, 2)
    if len(xys) == 0:
        raise ConfigError("a route needs at least one landmark")
    return xys


def _grid_graph(free: np.ndarray, cell_m: float) -> sparse.csr_matrix:
    """The symmetric 8-connected graph of the free cells (row-major indices), edge lengths in metres."""
    R, C = free.shape
    idx = np.arange(R * C).reshape(R, C)
    src, dst, length = [], [], []
    for dr, dc, step in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0))):
        a = (slice(0, R - dr), slice(max(0, -dc), C - max(0, dc)))
        b = (slice(dr, R), slice(max(0, dc), C + min(0, dc)))
        ok = free[a] & free[b]
        src.append(idx[a][ok])
        dst.append(idx[b][ok])
        length.append(np.full(int(ok.sum()), step * cell_m))
    s, d, w = np.concatenate(src), np.concatenate(dst), np.concatenate(length)
    return sparse.csr_matrix((np.r_[w, w], (np.r_[s, d], np.r_[d, s])), shape=(R * C, R * C))


def landmark_route_planner(tmap: TraversabilityMap, cell_m: float = 0.5) -> LandmarkRoutePlanner:
    """The planner of a map, built once and kept with the map's own search structures."""
    key = ("landmark_route_planner", float(cell_m))
    if key not in tmap._cache:
        tmap._cache[key] = LandmarkRoutePlanner(tmap, cell_m)
    return tmap._cache[key]


def optimal_route(tmap: TraversabilityMap, start_xy, landmark_xys, reach_m: float = 6.0) -> OptimalRoute:
    """The shortest obstacle-free path from start_xy that comes within reach_m of each landmark, in order."""
    return landmark_route_planner(tmap).route(start_xy, landmark_xys, reach_m)


# --- instructions -----------------------------------------------------------------------------------------------


def phrase_landmark(obj: ParkObject, rng: np.random.Generator) -> str:
    """The landmark named by its catalogue name or one of its synonyms, with its size and colour ('large blue
    solar array'; the colour is left out where the name already says it, as in 'red bollard')."""
    t = landmark_types()[obj.type]
    name = str(rng.choice((t.name, *t.synonyms)))
    words = [obj.size] if obj.size else []
    if obj.colour and obj.colour not in name.lower().split():
        words.append(obj.colour)
    return " ".join([*words, name])


# Chain wordings, mixed freely: an opener for the first landmark, a connective for each one in between, a closer
# for the stop. Every piece parses in every combination (checked exhaustively while writing them); wordings the
# offline parser misreads were left out (e.g. "; the X comes next", ". The next stop is X", ", after which you pass
# X", ", passing X" after an opener, "come to a stop at X", "Your final stop is X", "Once you reach X, you are
# done", "Visit X, Y and Z, in that order", "Finish at X, but pass Y first").
_OPENERS = ("Pass the {}", "Head to the {} first", "Go past the {}", "Start by visiting the {}",
            "First, go to the {}", "Make your way to the {}", "Drive to the {}", "Please go by the {}",
            "Navigate to the {}", "Begin by passing the {}", "Take me to the {}", "Swing by the {}",
            "Set off towards the {}", "Let's head to the {}", "Roll over to the {}", "Aim for the {} to begin with")
_CONNECTIVES = (", then the {}", ", then go past the {}", "; after that go by the {}", ". Next, pass the {}",
                ", continue past the {}", ", followed by the {}", ". After that, head for the {}",
                ", then make your way to the {}", ". Then drive by the {}", " and then the {}",
                ", and from there to the {}", ", then swing by the {}", ". Afterwards, roll past the {}",
                ", and then on to the {}", ". From there, cross over to the {}", ". Then keep going past the {}")
_CLOSERS = (", and stop at the {}.", ". Your destination is the {}.", ", then finish at the {}.",
            ". Finally, stop at the {}.", ", and end at the {}.", ". Stop when you reach the {}.",
            ", and finally halt next to the {}.", ". Keep going until you reach the {}.", ". The goal is the {}.",
            ", and wait by the {}.", ". Park next to the {}.", ", ending at the {}.", ". Wrap up at the {}.",
            ". Stop as soon as you get to the {}.", ". The {} is where you stop.", " before you stop at the {}.")
# Whole-sentence wordings: the landmarks before the stop as a list ({list}: 'the A, the B and the C'), some with
# the stop named first.
_LISTED = ("Go past {list}, then finish at the {last}.", "Before reaching the {last}, go past {list}.",
           "Stop at the {last} after you pass {list}.", "On your way to the {last}, pass {list}.",
           "Navigate via {list} to the {last}.", "Head towards the {last}, passing {list} on the way.",
           "Your route: {list}. Stop at the {last}.", "After {list}, come to a halt at the {last}.",
           "Travel past {list} and park next to the {last}.", "Once you have passed {list}, stop at the {last}.",
           "Pass {list} before stopping at the {last}.", "Drive by {list} on your way to the {last}.")


def compose_instruction(phrases: list[str], rng: np.random.Generator) -> str:
    """A varied natural instruction to visit the phrases' landmarks in order and stop at the last."""
    if len(phrases) < 2:
        raise ConfigError(f"an instruction needs at least 2 landmarks, got {len(phrases)}")
    *passed, last = phrases
    if rng.random() < 0.3:
        the = [f"the {p}" for p in passed]
        oxford = len(the) > 2 and rng.random() < 0.3
        joined = the[0] if len(the) == 1 else ", ".join(the[:-1]) + (", and " if oxford else " and ") + the[-1]
        return str(rng.choice(_LISTED)).format(list=joined, last=last)
    parts = [str(rng.choice(_OPENERS)).format(passed[0])]
    parts += [str(rng.choice(_CONNECTIVES)).format(p) for p in passed[1:]]
    parts.append(str(rng.choice(_CLOSERS)).format(last))
    return "".join(parts)


@functools.cache
def _parser():
    return make_extractor("offline")


def instruction_parses(instruction: str, expected_phrases: list[str]) -> bool:
    """Whether the offline parser reads exactly the expected landmark phrases, in order, from the instruction."""
    try:
        got = _parser().extract(instruction)
    except NoLandmarkError:
        return False
    return [normalise_phrase(p) for p in got] == [normalise_phrase(p) for p in expected_phrases]


# --- tasks ------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TaskConfig:
    """How a park's tasks are drawn. target_length_m None: the paper's length for the park's kind (PAPER_LENGTH_M);
    the draw closest to it is kept, the first within length_tolerance (relative) at once, among `tries` draws."""

    tasks: int = 4
    landmarks: tuple[int, int] = (3, 5)  # fewest and most landmarks per instruction
    target_length_m: float | None = None
    length_tolerance: float = 0.15
    reach_m: float = 6.0
    tries: int = 400

    def __post_init__(self) -> None:
        if not (isinstance(self.tasks, int) and self.tasks >= 1):
            raise ConfigError(f"tasks must be a positive integer, got {self.tasks!r}")
        lm = tuple(self.landmarks) if isinstance(self.landmarks, (tuple, list)) else ()
        if not (len(lm) == 2 and all(isinstance(k, int) for k in lm) and 2 <= lm[0] <= lm[1]):
            raise ConfigError(f"landmarks must be (fewest, most) integers with 2 <= fewest <= most, got "
                              f"{self.landmarks!r}")
        object.__setattr__(self, "landmarks", lm)
        if not (self.target_length_m is None or _positive(self.target_length_m)):
            raise ConfigError(f"target_length_m must be a positive number of metres or None, got "
                              f"{self.target_length_m!r}")
        if not (isinstance(self.length_tolerance, (int, float)) and 0 <= self.length_tolerance < 1):
            raise ConfigError(f"length_tolerance must be within [0, 1), got {self.length_tolerance!r}")
        if not _positive(self.reach_m):
            raise ConfigError(f"reach_m must be a positive number of metres, got {self.reach_m!r}")
        if not (isinstance(self.tries, int) and self.tries >= 1):
            raise ConfigError(f"tries must be a positive integer, got {self.tries!r}")


@dataclass
class TaskSpec:
    """One navigation task: start pose, instruction and the ordered landmarks with their ground-truth route."""

    index: int
    instruction: str
    landmark_ids: list[int]  # ParkObject ids, in travel order
    landmark_types: list[str]
    landmark_xy: np.ndarray  # [n, 2] landmark centres, local metres
    start: tuple[float, float, float]  # x, y, yaw (facing along the first leg of the optimal path)
    optimal: OptimalRoute
    phrases: list[str]  # the landmark phrases as the parser should read them (normalised), in travel order


def make_tasks(park: Park, tmap: TraversabilityMap, config: TaskConfig | None = None, seed: int = 0) -> list[TaskSpec]:
    """The park's navigation tasks, deterministic in (park kind, park seed, seed). Small parks that cannot reach
    the target length get their longest-fitting draws (give a target_length_m for them)."""
    config = config or TaskConfig()
    landmarks = park.landmarks
    if len(landmarks) < config.landmarks[0]:
        raise ConfigError(f"landmarks: the park has {len(landmarks)} landmarks, fewer than {config.landmarks[0]}")
    target = config.target_length_m or PAPER_LENGTH_M[park.config.kind]
    planner = landmark_route_planner(tmap)
    rng = np.random.default_rng([seed, KINDS.index(park.config.kind), park.config.seed])
    tasks = []
    for index in range(config.tasks):
        start, order, approach = _draw_task(planner, landmarks, config, target, rng)
        chosen = [landmarks[k] for k in order]
        optimal = planner.exact_route(start, [(o.x, o.y) for o in chosen], approach, config.reach_m)
        step = optimal.points[1] - optimal.points[0]
        for _ in range(_PHRASING_TRIES):
            raw = [phrase_landmark(o, rng) for o in chosen]
            instruction = compose_instruction(raw, rng)
            if instruction_parses(instruction, raw):
                break
        tasks.append(TaskSpec(index=index, instruction=instruction, landmark_ids=[o.id for o in chosen],
                              landmark_types=[o.type for o in chosen],
                              landmark_xy=np.array([[o.x, o.y] for o in chosen], dtype=float),
                              start=(float(start[0]), float(start[1]), math.atan2(step[1], step[0])),
                              optimal=optimal, phrases=[normalise_phrase(p) for p in raw]))
    return tasks


def _draw_task(planner: LandmarkRoutePlanner, landmarks: list[ParkObject], config: TaskConfig, target: float,
               rng: np.random.Generator) -> tuple[np.ndarray, list[int], np.ndarray]:
    """(start, landmark indices, approach points) of the first draw whose route length, estimated from the grid's,
    is within tolerance of the target, else of the closest one; draws whose lower bound is off get no grid route."""
    xy = np.array([[o.x, o.y] for o in landmarks], dtype=float)
    free_nodes = np.flatnonzero(planner.free.ravel())
    lo, hi = config.landmarks[0], min(config.landmarks[1], len(landmarks))
    draws, bounds = [], []
    for _ in range(config.tries):
        start = planner.cell_centres(rng.choice(free_nodes))
        k = int(rng.integers(lo, hi + 1))
        eligible = np.flatnonzero(np.hypot(*(xy - start).T) > config.reach_m)
        if len(eligible) < k:
            continue
        order = [int(i) for i in rng.choice(eligible, size=k, replace=False)]
        bound = planner.lower_bound(start, xy[order], config.reach_m)
        if math.isfinite(bound):
            draws.append((start, order))
            bounds.append(bound)
    tolerance = config.length_tolerance * target
    miss = np.abs(np.array(bounds) / _GRID_STRETCH - target)
    inside = miss <= tolerance
    # Draws within tolerance by their bound in the order drawn (so that neither the length nor the number of
    # landmarks is pulled to what fits the target best), then the others nearest first.
    ranking = np.lexsort((np.where(inside, 0.0, miss), ~inside))
    best = None
    for i in ranking[:_GRID_CHECKS]:
        start, order = draws[i]
        try:
            approach, length = planner.grid_route(start, xy[order], config.reach_m)
        except NoPathError:
            continue
        off = abs(length / _GRID_STRETCH - target)
        if best is None or off < best[3]:
            best = (start, order, approach, off)
        if off <= tolerance:
            break
    if best is None:
        raise NoPathError(f"no route through {lo}-{hi} of the park's landmarks found in {config.tries} draws")
    return best[0], best[1], best[2]


# --- JSON -------------------------------------------------------------------------------------------------------


def task_to_json(spec: TaskSpec) -> dict:
    """A JSON-safe record of a task (floats kept exactly, so task_from_json restores it)."""
    o = spec.optimal
    return {"index": spec.index, "instruction": spec.instruction, "landmark_ids": list(spec.landmark_ids),
            "landmark_types": list(spec.landmark_types), "landmark_xy": spec.landmark_xy.tolist(),
            "start": [float(v) for v in spec.start], "phrases": list(spec.phrases),
            "optimal": {"points": o.points.tolist(), "length_m": o.length_m,
                        "approach_points": o.approach_points.tolist(), "leg_lengths": list(o.leg_lengths)}}


def task_from_json(d: dict) -> TaskSpec:
    """The task of a task_to_json record; DatasetError when the record is malformed."""
    try:
        o = d["optimal"]
        optimal = OptimalRoute(points=np.array(o["points"], dtype=float).reshape(-1, 2), length_m=float(o["length_m"]),
                               approach_points=np.array(o["approach_points"], dtype=float).reshape(-1, 2),
                               leg_lengths=tuple(float(v) for v in o["leg_lengths"]))
        x, y, yaw = (float(v) for v in d["start"])
        return TaskSpec(index=int(d["index"]), instruction=str(d["instruction"]),
                        landmark_ids=[int(v) for v in d["landmark_ids"]],
                        landmark_types=[str(v) for v in d["landmark_types"]],
                        landmark_xy=np.array(d["landmark_xy"], dtype=float).reshape(-1, 2), start=(x, y, yaw),
                        optimal=optimal, phrases=[str(v) for v in d["phrases"]])
    except (KeyError, TypeError, ValueError) as exc:
        raise DatasetError(f"malformed task record: {exc!r}") from exc


def landmark_for_phrase(park: Park, phrase: str) -> ParkObject:
    """The park's landmark a phrase names: the one whose catalogue name or a synonym occurs in it (the longest
    such name wins, so "red road post" is the road post, not a post); DatasetError when none does."""
    text = f" {normalise_phrase(phrase)} "
    best, best_len = None, 0
    for obj in park.landmarks:
        t = landmark_types()[obj.type]
        for name in (t.name, *t.synonyms):
            if f" {name.lower()} " in text and len(name) > best_len:
                best, best_len = obj, len(name)
    if best is None:
        raise DatasetError(f"the park has no landmark that {phrase!r} names")
    return best


def task_for_instruction(park: Park, tmap: TraversabilityMap, instruction: str, phrases: list[str], *,
                         reach_m: float = 6.0, seed: int = 0, start_distance_m: tuple[float, float] = (40.0, 80.0)
                         ) -> TaskSpec:
    """A task for a given instruction (the demo's): its phrases are matched to the park's landmarks by name, and
    the start is a free point `start_distance_m` from the first landmark (drawn with `seed`), facing along the
    first leg of the ground-truth route."""
    chosen = [landmark_for_phrase(park, p) for p in phrases]
    xy = np.array([[o.x, o.y] for o in chosen], dtype=float)
    planner = landmark_route_planner(tmap)
    rng = np.random.default_rng([seed, 11])
    free = planner.cell_centres(np.flatnonzero(planner.free.ravel()))
    d = np.hypot(*(free - xy[0]).T)
    pool = free[(d >= start_distance_m[0]) & (d <= start_distance_m[1])]
    if not len(pool):
        raise NoPathError(f"no free start {start_distance_m[0]:.0f}-{start_distance_m[1]:.0f} m from {phrases[0]!r}")
    for start in pool[rng.permutation(len(pool))[:50]]:
        try:
            optimal = planner.route(start, xy, reach_m)
        except NoPathError:
            continue
        step = optimal.points[1] - optimal.points[0]
        return TaskSpec(index=0, instruction=instruction, landmark_ids=[o.id for o in chosen],
                        landmark_types=[o.type for o in chosen], landmark_xy=xy,
                        start=(float(start[0]), float(start[1]), math.atan2(step[1], step[0])), optimal=optimal,
                        phrases=[normalise_phrase(p) for p in phrases])
    raise NoPathError(f"no start found from which every landmark of {instruction!r} can be reached")


class CostToGo:
    """The ground-truth length still to drive from a point: the shortest path to the next landmark's reach disk
    (the grid distance field of that disk, corrected for the 8-connected overestimate) plus the exact lengths of the
    task's later legs. The intervention rules use it to tell a robot that heads the wrong way from one that takes
    another sensible route: any route to the goal keeps it falling."""

    def __init__(self, tmap: TraversabilityMap, spec: TaskSpec, reach_m: float) -> None:
        from scipy import ndimage

        self.planner = landmark_route_planner(tmap)
        self.fields = [self.planner._disk(xy, reach_m)[1] for xy in spec.landmark_xy]
        legs = list(spec.optimal.leg_lengths)
        self.after = [float(sum(legs[j + 1:])) for j in range(len(legs))]  # exact length after reaching disk j
        free = self.planner.free
        # Blocked cells (a robot touching an obstacle sits in one) take the value of the nearest free cell.
        _, (rows, cols) = ndimage.distance_transform_edt(~free, return_indices=True)
        self._nearest = rows * free.shape[1] + cols

    def __call__(self, x: float, y: float, stage: int) -> float:
        """Metres still to drive from (x, y) when landmark `stage` (0-based) is the next one to reach."""
        p = self.planner
        R, C = p.free.shape
        r = min(max(int((p.tmap.frame.height_m - y) / p.cell_m), 0), R - 1)
        c = min(max(int(x / p.cell_m), 0), C - 1)
        stage = min(stage, len(self.fields) - 1)
        d = float(self.fields[stage][self._nearest[r, c]]) / _GRID_STRETCH
        return d + self.after[stage]
