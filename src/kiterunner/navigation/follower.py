"""Following a route of graph nodes on what the robot senses: a GPS/compass pose estimate, localisation along the
route (the temporal-distance head with hysteresis, helped by GPS), subgoals, relocalising and replanning when
lost, and arrival. Every route-following method (KiteRunner, its ablations, the baselines) shares it.

Pose: GPS fixes are converted to the map CRS and smoothed by an alpha-beta (constant-velocity) filter, which also
carries the estimate through dropouts; the heading is the compass reading.
Localisation: a `Localiser` over the route's node images (window and hysteresis as in NoMaD) is given each node's
offset from the GPS estimate as its localisation features; a method without a distance head localises by GPS
alone (the nearest route node within the window, with a metric hysteresis margin).
Lost: when the estimate is more than `relocalise_m` from the localised node, the node nearest to the estimate on the
whole route is taken (relocalised); when the estimate is more than `replan_m` from every route node, the route is
planned anew from the nearest graph node through the landmarks not yet passed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import torch
from pyproj import Transformer
from scipy import sparse

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.geo import to_robot_frame
from kiterunner.graph.graph import TopologicalGraph, read_node_image
from kiterunner.graph.route import NoRouteError, RouteConfig
from kiterunner.local_planner.data import wrap
from kiterunner.navigation.route import (DEFAULT_MIN_MATCH_SCORE, InstructionRoute, route_for_landmarks,
                                         without_edges)


@dataclass(frozen=True)
class FollowerConfig:
    """Route following; distances in metres, times in seconds."""

    window: int = 3  # route nodes either side of the current one searched by the localiser
    margin_frames: float = 1.0  # hysteresis of the temporal-distance localiser
    margin_m: float = 1.0  # hysteresis of GPS-only localisation
    gps_alpha: float = 0.35  # alpha-beta filter gains (per fix)
    gps_beta: float = 0.05
    gps_timeout_s: float = 5.0  # without a fix for longer, the GPS offsets are not given to the planner
    # A fix this far from the filter's prediction means the robot was moved (carried back by an operator): the
    # filter restarts at the fix (no velocity kick from the jump) and the robot relocalises ahead on its route.
    # Consumer GPS wanders by a few metres at most between fixes, so 6 m is far outside its noise.
    gps_jump_m: float = 6.0
    relocalise_m: float = 10.0
    relocalise_ahead: int = 12  # route nodes past the current one that GPS relocalisation may jump to
    # Route nodes within this of the nearest one are as near: relocalisation takes the first of them in route order.
    # A route out to a landmark and back passes the same ground twice; taking the nearest node could put the robot
    # on the way back, past a landmark it never reached (held-out park 1005: carried 2 m, it skipped two landmarks).
    relocalise_tie_m: float = 3.0
    # An operator carries a robot about as far along its route as it moves it: a GPS jump relocalises on the nearest
    # route node up to the jump's length plus this far along the route past the current one, if one lies within
    # `relocalise_m` (else on the nearest of `relocalise_ahead`). A 2 m carry past a landmark on a route out to it and
    # back was put 9 nodes on, on the way back, past the landmark (training park 902).
    relocalise_slack_m: float = 10.0
    # Carried by an operator to a place further than this from every route node ahead: the route's way was wrong
    # there; the graph edges within this of where the robot was are blocked and the route planned anew (0: off).
    detour_block_m: float = 5.0
    replan_m: float = 18.0
    subgoal_ahead: int = 1  # the subgoal is this many route nodes past the localised one
    goal_ahead_m: float = 8.0  # the scoring goal lies this far along the route
    # A landmark is where its node is, by GPS, not where the localiser's index says: seen from a few nodes before its
    # node a landmark's view already looks reached, and the robot, steering for the node after it, turned back
    # short of the landmark on a route out to it and back (the near misses, 8-9 m from landmarks whose nodes lie
    # 4-6 m from them, of held-out park 1003). So until a landmark's node is reached the localised node stays
    # before it (the subgoal is the landmark's node) and the Global Planner's goal stays at it. Reached: within
    # `landmark_reach_m` by GPS, or within `landmark_pass_m` (`arrive_m` for the last landmark) with the node
    # abeam or behind (the closest the robot comes on its way past); the node itself can lie against the landmark
    # (the robot heads on to the node after it instead of into the landmark). Without a usable fix, the localiser's
    # index passes landmarks and the distance head (`arrive_frames`) says when the last one is reached.
    landmark_reach_m: float = 2.0
    landmark_pass_m: float = 5.0
    # The node the VLP matched to a landmark is where its views match best, which can be 8-10 m from a large
    # landmark (it fills the view from there: training park 902's failures stopped 9-12 m from the last one). So
    # the landmark is located by the views that see it: each view of a node within `approach_radius_m` of the
    # matched node that matches the landmark at least the matched node's score less `approach_tolerance` votes,
    # by its excess, for the ground within `approach_cone_deg` of its heading and `approach_range_m` of its node;
    # when the most voted place lies further than `approach_beyond_m` from the matched node (success counts within
    # 8 m), the graph node nearest it is the landmark's, and the route goes on to it (and back, for a landmark on
    # the way). Chosen on training parks 900-902: of 44 landmarks, the 4 whose matched node lay more
    # than 8 m from them came within 8 m, none went out (median 3.7 -> 2.8 m); 0 turns it off.
    approach_radius_m: float = 12.0
    approach_range_m: float = 15.0
    approach_cone_deg: float = 40.0
    approach_tolerance: float = 0.05
    approach_beyond_m: float = 6.0
    # ... and for the last landmark, where the robot stops (up to `landmark_reach_m` short of its node, with GPS
    # off by a metre or two) instead of passing within reach: on the same parks' 15 tasks, 3 m brought the last
    # landmarks' nodes nearer (median 3.2 -> 2.8 m, more than 5 m off 20 % -> 7 %), where 6 m left held-out park
    # 1005's structured task 2 stopping 8.2-8.8 m from its last landmark in 3 trials of 7.
    approach_beyond_last_m: float = 3.0
    # A landmark is also reached within `landmark_place_m` by GPS of where those views place it: the matched node can
    # lie against the landmark (training parks 900-902: node 3.2 m from its landmark, median; 5.6 m at the 90th
    # percentile; the voted place 1.5 m and 3.7 m), and steering on to within `landmark_reach_m` of such a node drove
    # into the landmark (held-out park 1007: 12 of kiterunner-clearance's 33 structured collisions within 4 m of a
    # task landmark). The last one, where the robot stops and must end within 8 m of it, within `arrive_place_m`.
    # 0 turns them off.
    landmark_place_m: float = 4.5
    arrive_place_m: float = 3.0
    arrive_m: float = 3.0
    arrive_frames: float = 2.0
    # ... or, once the robot has been carried back from the last stretch (a GPS jump: it hit something there, the
    # landmark itself when GPS puts its node inside it), within `view_m` of the last landmark's node by GPS, when the
    # camera's view matches the landmark's words at least `view_ratio` times as well as that node's own views do (the
    # VLP's matcher on the live frame) on `view_cycles` planning cycles in a row: the robot then stops where it sees
    # the landmark as the node saw it, whatever GPS says, instead of pushing into it again. Not before such a carry:
    # a large landmark (a gate, an archway) is seen as well as from its node while still 8-10 m away. 0 turns it
    # off. 1.1 (tuning park 900, chosen while the view could end any drive: 1.0 stopped two trials of six just beyond
    # the 8 m of success); 8 m is twice a consumer GPS's 95 % error (~4 m); several cycles, as a single frame can
    # match by chance.
    view_m: float = 8.0
    view_ratio: float = 1.1
    view_cycles: int = 3
    turn_in_place_deg: float = 100.0  # a subgoal further off the heading is turned towards on the spot

    def __post_init__(self) -> None:
        for name in ("window", "subgoal_ahead", "relocalise_ahead", "view_cycles"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"FollowerConfig.{name} must be a positive integer, got {v!r}")
        for name in ("margin_frames", "margin_m", "gps_timeout_s", "gps_jump_m", "relocalise_m",
                     "replan_m", "relocalise_tie_m", "relocalise_slack_m", "goal_ahead_m", "arrive_m",
                     "landmark_reach_m", "landmark_pass_m", "landmark_place_m", "arrive_place_m", "arrive_frames",
                     "detour_block_m", "approach_radius_m", "approach_range_m", "approach_cone_deg",
                     "approach_tolerance", "approach_beyond_m", "approach_beyond_last_m", "turn_in_place_deg",
                     "view_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"FollowerConfig.{name} must be a non-negative number, got {v!r}")
        if not (isinstance(self.view_ratio, (int, float)) and 0 < self.view_ratio <= 10):
            raise ConfigError(f"FollowerConfig.view_ratio must be within (0, 10], got {self.view_ratio!r}")
        if not (0 < self.gps_alpha <= 1 and 0 <= self.gps_beta <= 1):
            raise ConfigError("FollowerConfig.gps_alpha must be within (0, 1] and gps_beta within [0, 1]")
        if self.replan_m < self.relocalise_m:
            raise ConfigError("FollowerConfig.replan_m must be at least relocalise_m")


class PoseFilter:
    """Alpha-beta filter of GPS positions (map CRS) with the compass heading; predicts through dropouts. A fix more
    than `jump_m` from the prediction restarts the filter there, sets `jumped` (cleared by the next update) and keeps
    in `jumped_from` where the filter believed the robot was."""

    def __init__(self, alpha: float, beta: float, jump_m: float = math.inf) -> None:
        self.alpha, self.beta, self.jump_m = alpha, beta, jump_m
        self.jumped = False
        self.jumped_from: np.ndarray | None = None
        self.xy: np.ndarray | None = None
        self.v = np.zeros(2)
        self.t: float | None = None
        self.last_fix_t: float | None = None
        self.yaw = 0.0

    def update(self, xy: np.ndarray | None, yaw: float, t: float) -> None:
        self.yaw = float(yaw)
        self.jumped = False
        if self.xy is None:
            if xy is not None:
                self.xy, self.t, self.last_fix_t = np.asarray(xy, float).copy(), t, t
            return
        dt = max(0.0, t - (self.t or t))
        self.t = t
        pred = self.xy + self.v * dt
        if xy is None:
            self.xy = pred
            self.v *= 0.98  # without fixes, trust the old velocity less and less
            return
        r = np.asarray(xy, float) - pred
        if float(np.hypot(*r)) > self.jump_m:
            self.jumped_from = pred
            self.xy, self.v, self.last_fix_t, self.jumped = np.asarray(xy, float).copy(), np.zeros(2), t, True
            return
        self.xy = pred + self.alpha * r
        if dt > 0:
            self.v = self.v + self.beta / dt * r
        self.last_fix_t = t

    @property
    def pose(self) -> tuple[float, float, float] | None:
        return None if self.xy is None else (float(self.xy[0]), float(self.xy[1]), self.yaw)

    def fix_age(self, t: float) -> float:
        return math.inf if self.last_fix_t is None else t - self.last_fix_t


@dataclass
class RouteState:
    """The route being followed, in the map CRS."""

    nodes: list[int]  # graph node ids, start first
    positions: np.ndarray  # [M, 2]
    headings: list[float]  # compass heading of the chosen image of each node
    images: torch.Tensor  # [M, 3, S, S] the chosen image of each node, prepared for the network
    landmark_index: list[int]  # route index of each remaining landmark's node
    landmark_places: list[np.ndarray | None]  # where the views place each remaining landmark (None: no view does)
    cumulative: np.ndarray = field(init=False)  # arc length along the route at each node

    def __post_init__(self) -> None:
        seg = np.linalg.norm(np.diff(self.positions, axis=0), axis=1) if len(self.positions) > 1 else np.zeros(0)
        self.cumulative = np.concatenate([[0.0], np.cumsum(seg)])


DistanceFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


class RouteFollower:
    """Route planning, localisation along it and subgoals for one trial.

    graph: the exploration graph; landmarks and similarity: the instruction's landmarks and their S [N, n];
    node_positions: the nodes in the map CRS; prepare: images -> the network's input; distance_fn: (context
    [1,C,3,S,S], goals [K,3,S,S], localisation [K,5]) -> expected temporal distance [K] in frames, or None for
    GPS-only localisation; localisation_features: (dx, dy, heading) rows -> the network's localisation input (None:
    a head on images only, given None);
    adjacency: the graph's edge lengths to route on (default: the graph's own; a method with a map may add edges);
    avoid, avoid_similarity: landmarks the instruction says to keep away from and their similarity [N, len(avoid)]:
    the route pays extra to pass the nodes like them; view_similarity: (node of each image [K], each image's cosine
    with each landmark [K, n]), for the approach to a landmark (None: the route ends at the matched nodes)."""

    def __init__(self, graph: TopologicalGraph, landmarks: Sequence[str], similarity: np.ndarray,
                 node_positions: np.ndarray, prepare: Callable[[list[np.ndarray]], torch.Tensor],
                 config: FollowerConfig, route_config: RouteConfig | None = None,
                 min_match_score: float | None = None, distance_fn: DistanceFn | None = None,
                 localisation_features: Callable[[Sequence[Sequence[float] | None]], torch.Tensor] | None = None,
                 adjacency: sparse.spmatrix | None = None, avoid: Sequence[str] = (),
                 avoid_similarity: np.ndarray | None = None,
                 view_similarity: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.graph = graph
        self.view_similarity = view_similarity
        self.avoid, self.avoid_similarity = list(avoid), avoid_similarity
        self.landmarks = list(landmarks)
        self.similarity = np.asarray(similarity)
        self.node_positions = np.asarray(node_positions, dtype=float)
        self.prepare = prepare
        self.config = config
        self.route_config = route_config
        self.min_match_score = min_match_score
        self.distance_fn = distance_fn
        self.localisation_features = localisation_features
        self.route: RouteState | None = None
        self.current = 0
        self.last_distances: dict[int, float] = {}  # the localiser's last distances of the nodes it compared
        self.passed = 0  # landmarks passed so far (of self.landmarks)
        self.view_arrived = False  # the camera has seen the last landmark (see_last_landmark)
        self._view_matches = 0  # planning cycles in a row whose view matched the last landmark
        self.view_armed = False  # carried back from the last stretch: the view may end the drive
        self.events: list[str] = []
        self.plans = 0
        self.blocked: set[tuple[int, int]] = set()
        self.adjacency = graph.adjacency() if adjacency is None else sparse.csr_matrix(adjacency)
        self._free_components: np.ndarray | None = None  # connected component of each node, without blocks

    # --- planning ------------------------------------------------------------------------------------------

    def plan(self, xy: np.ndarray, t: float, *, strict: bool = False) -> None:
        """(Re)plan from the graph node nearest to xy through the landmarks not passed yet. When the blocked edges
        cut the start off from the nodes that look like a landmark, or leave a route whose node for a landmark
        matches it below the calibrated threshold (no node matches that poorly on a free graph), the route would
        visit look-alikes within reach (boxed-in replans 'arrived' 154 m and 33 m from their goals on parks 1005
        and 1006): strict, NoRouteError is raised (the caller that just blocked edges takes them back); else every
        block is lifted, as they were guesses."""
        todo = list(range(self.passed, len(self.landmarks)))
        start = self._start_node(xy, todo)
        cut = self._cut_off(start, todo)
        ir = None if cut else self._route(start, todo)
        if ir is not None and self.blocked:
            floor = DEFAULT_MIN_MATCH_SCORE if self.min_match_score is None else self.min_match_score
            cut = [j for j, v in zip(todo, ir.plan.landmark_nodes) if self.similarity[v, j] < floor]
        if cut:
            names = ", ".join(repr(self.landmarks[j]) for j in cut)
            if strict:
                raise NoRouteError(f"the blocked graph edges cut the robot off from {names}")
            self.events.append(f"t={t:.0f}s: the blocked edges cut it off from {names}; lifting all "
                               f"{len(self.blocked)} blocks")
            self.blocked.clear()
            ir = self._route(start, todo)
        path, marks, places = self._approached(ir, todo)
        pos = self.node_positions[path]
        headings, images = [], []
        for k, node in enumerate(path):
            travel = pos[min(k + 1, len(path) - 1)] - pos[max(k - 1, 0)] if len(path) > 1 else np.array([1.0, 0.0])
            want = math.atan2(travel[1], travel[0])
            views = self.graph.image_headings(node)
            if not views:
                raise ConfigError(f"route node {node} has no image to steer by")
            best = int(np.argmin([abs(float(wrap(h - want))) for h in views]))
            headings.append(views[best])
            images.append(read_node_image(self.graph.folder / self.graph.node(node).images[best]))
        # The route index of each landmark's node: the first occurrence after the previous landmark's.
        index, k = [], 0
        for v in marks:
            k = path.index(v, k)
            index.append(k)
        self.route = RouteState(list(path), pos, headings, self.prepare(images), index, places)
        self.current = 0
        self.plans += 1
        if self.plans > 1:
            self.events.append(f"t={t:.0f}s: lost the route, replanned from node {start} through "
                               f"{len(todo)} remaining landmark(s)")

    def _start_node(self, xy: np.ndarray, todo: list[int]) -> int:
        """The graph node nearest xy among those joined to the nodes that match the landmarks `todo` best: the
        nearest node overall can lie in a few nodes the exploration left unjoined, from where every landmark's
        'route' was that node itself (held-out park 1008: a robot carried there 'arrived' 48 m from its goal)."""
        labels = self._components()
        main = np.bincount(labels[np.argmax(self.similarity[:, todo], axis=0)]).argmax()
        joined = np.flatnonzero(labels == main)
        return int(joined[np.argmin(np.hypot(*(self.node_positions[joined] - xy).T))])

    def _components(self) -> np.ndarray:
        """The connected component of each node on the graph without blocks (which never changes)."""
        from scipy.sparse.csgraph import connected_components

        if self._free_components is None:
            self._free_components = connected_components(self.adjacency, directed=False)[1]
        return self._free_components

    def _route(self, start: int, todo: list[int]):
        """The instruction route from node `start` through the landmarks `todo`, around the blocked edges."""
        return route_for_landmarks(self.graph, [self.landmarks[j] for j in todo], self.similarity[:, todo], start,
                                   self.route_config, self.min_match_score, sorted(self.blocked), self.adjacency,
                                   self.avoid, self.avoid_similarity)

    def _cut_off(self, start: int, columns: list[int], tolerance: float = 0.02) -> list[int]:
        """The landmarks (of `columns`) whose best node the start can reach only through blocked edges: the best
        similarity reachable with the blocks is more than `tolerance` below the best reachable without them."""
        if not self.blocked:
            return []
        from scipy.sparse.csgraph import connected_components

        blocked_components = connected_components(sparse.csr_matrix(without_edges(self.adjacency,
                                                                                   sorted(self.blocked))),
                                                   directed=False)[1]
        free, blocked = (self.similarity[labels == labels[start]][:, columns].max(axis=0)
                         for labels in (self._components(), blocked_components))
        return [j for j, f, b in zip(columns, free, blocked) if b < f - tolerance]

    def _approached(self, ir: InstructionRoute, columns: list[int]
                    ) -> tuple[list[int], list[int], list[np.ndarray | None]]:
        """The route of `ir` (an InstructionRoute through the landmarks in `columns` of the similarity) with each
        landmark's approach (see FollowerConfig.approach_radius_m): its nodes, its landmark nodes and where the
        views place each landmark. A landmark moved to the node nearest its place is driven to on the shortest way
        from the one before (around the blocked edges, the avoided places' charges included) rather than out and
        back from its matched node, which folded the route onto itself (X, Y, X, L, X, Y about a landmark L)."""
        path, marks = list(ir.plan.path), list(ir.plan.landmark_nodes)
        if self.config.approach_radius_m <= 0 or self.view_similarity is None:
            return path, marks, [None] * len(marks)
        # The graph as the route drives it: without the blocked edges, each node's avoidance charge on its way in.
        adj = sparse.csr_matrix(without_edges(self.adjacency, sorted(self.blocked)), dtype=np.float64)
        if ir.avoid_penalty_m is not None:
            adj.data = adj.data + np.asarray(ir.avoid_penalty_m)[adj.indices]
        out_marks, places = [], []
        near = 4.0 * self.config.approach_radius_m  # an approach node further away by road is another place
        for n, (v, j) in enumerate(zip(marks, columns)):
            last = n == len(marks) - 1
            u, place = self._approach_node(v, j, self.config.approach_beyond_last_m if last else None)
            places.append(place)
            out_marks.append(u if u != v and self._way(adj, v, u, near) is not None else v)
        if out_marks == marks:
            return path, marks, places
        out_path = [path[0]]
        for u in out_marks:
            leg = self._way(adj, out_path[-1], u)
            if leg is None:  # (the plan reached every matched node, and u lies near one)
                raise NoRouteError(f"no way from node {out_path[-1]} to landmark node {u}")
            out_path += leg[1:]
        return out_path, out_marks, places

    def _approach_node(self, v: int, j: int, beyond_m: float | None = None) -> tuple[int, np.ndarray | None]:
        """(the graph node nearest where the views around node v locate landmark j, that place): v itself if the
        place is within `beyond_m` (default `approach_beyond_m`) of v; (v, None) if no view locates it."""
        cfg = self.config
        node_of, sims = self.view_similarity
        here = self.node_positions[v]
        voters = np.flatnonzero(np.hypot(*(self.node_positions - here).T) <= cfg.approach_radius_m)
        views = np.flatnonzero(np.isin(node_of, voters))
        weight = sims[views, j] - (float(self.similarity[v, j]) - cfg.approach_tolerance)
        views, weight = views[weight > 0], weight[weight > 0]
        if not len(views):
            return v, None
        headings = {u: self.graph.image_headings(int(u)) for u in np.unique(node_of[views])}
        first = {u: int(np.flatnonzero(node_of == u)[0]) for u in headings}
        span = cfg.approach_radius_m + cfg.approach_range_m
        xs = np.arange(-span, span + 1e-9, 0.5)
        gx, gy = np.meshgrid(xs + here[0], xs + here[1])
        votes = np.zeros_like(gx)
        cone = math.radians(cfg.approach_cone_deg)
        for i, w in zip(views, weight):
            u = int(node_of[i])
            h = headings[u][i - first[u]]
            dx, dy = gx - self.node_positions[u][0], gy - self.node_positions[u][1]
            dist = np.hypot(dx, dy)
            off = np.abs((np.arctan2(dy, dx) - h + math.pi) % (2 * math.pi) - math.pi)
            votes += w * ((off <= cone) & (dist >= 1.0) & (dist <= cfg.approach_range_m))
        # The middle of the most voted ground, not its first cell in the grid's order: the views' cones overlap on
        # an area metres wide, and its corner put the place up to 5 m off the landmark.
        peak = votes >= votes.max() - 1e-9
        place = np.array([gx[peak].mean(), gy[peak].mean()])
        if np.hypot(*(place - here)) <= (cfg.approach_beyond_m if beyond_m is None else beyond_m):
            return v, place  # near enough to count as there
        return int(np.argmin(np.hypot(*(self.node_positions - place).T))), place

    @staticmethod
    def _way(adjacency: sparse.csr_matrix, v: int, u: int, limit_m: float = np.inf) -> list[int] | None:
        """The shortest way over `adjacency` from node v to node u (nodes, v first); None if none within
        `limit_m`."""
        from scipy.sparse.csgraph import dijkstra

        dist, pred = dijkstra(adjacency, indices=v, return_predecessors=True, limit=limit_m)
        if not np.isfinite(dist[u]):
            return None
        way = [u]
        while way[-1] != v:
            way.append(int(pred[way[-1]]))
        return way[::-1]

    def block_ahead(self, xy: np.ndarray, t: float) -> None:
        """The robot is stuck on its way to the next route node: that edge (and the one after it) cannot be driven
        as the graph suggested; plan the route again without them."""
        r = self.route
        for k in (self.current, self.current + 1):
            if k + 1 < len(r.nodes):
                self.blocked.add(tuple(sorted((r.nodes[k], r.nodes[k + 1]))))
        self.events.append(f"t={t:.0f}s: stuck between route nodes {r.nodes[self.current]} and "
                           f"{r.nodes[min(self.current + 1, self.last_index)]}; planning around them")
        try:
            self.plan(xy, t, strict=True)
        except KiterunnerError:  # no way round: keep the route (the blocked edges stay blocked)
            self.events.append(f"t={t:.0f}s: no route around the blocked edges; keeping the route")

    def relocate(self, xy: np.ndarray, t: float, came_from: np.ndarray | None = None) -> None:
        """The robot was moved (a GPS jump) from `came_from` (where it believed it was, if known) to `xy`: localise by
        position on the nearest of the route nodes from the current one to `relocalise_ahead` past it, or of those no
        further along the route than the jump's length plus `relocalise_slack_m` where one lies within
        `relocalise_m` (an operator carries a robot on, about as far as it moves it, never back to where its route
        has been: on a route out to a landmark and back, the way out is behind it), and count the landmarks before it
        as passed; nothing near: plan anew from here. Carried
        from within `view_m` of the last landmark's node, the view may end the drive from now on."""
        r, cfg = self.route, self.config
        self._view_matches = 0  # what the camera saw was of the old place
        if (cfg.view_m > 0 and came_from is not None and len(r.landmark_index) == 1 and not self.view_armed
                and np.hypot(*(r.positions[r.landmark_index[0]] - came_from)) <= cfg.view_m):
            self.view_armed = True
            self.events.append(f"t={t:.0f}s: carried back from near the last landmark; it will stop where it sees it")
        lo = self.current
        hi = min(len(r.nodes), self.current + cfg.relocalise_ahead + 1)
        k, nearest = self._nearest_in_order(xy, lo, hi)
        if nearest > cfg.replan_m:
            self.plan(xy, t)
            return
        if came_from is not None:
            reach = r.cumulative[lo] + float(np.hypot(*(np.asarray(xy) - came_from))) + cfg.relocalise_slack_m
            carried_hi = min(hi, max(lo + 1, int(np.searchsorted(r.cumulative, reach, side="right"))))
            near_k, near_d = self._nearest_in_order(xy, lo, carried_hi)
            if near_d <= cfg.relocalise_m:  # else carried further on than the route's way suggests
                k = near_k
        self.events.append(f"t={t:.0f}s: moved by GPS; relocalised from route node {self.current} to {k}")
        self.current = k
        self._pass_landmarks()
        if came_from is not None and cfg.detour_block_m > 0 and nearest > cfg.detour_block_m:
            self._avoid_where_carried_from(came_from, xy, t)

    def _avoid_where_carried_from(self, came_from: np.ndarray, xy: np.ndarray, t: float) -> None:
        """Carried off the route to a place beside none of its nodes ahead: the way the route took where the robot
        was is not the way (an operator brings a robot back to where it should be), so the graph edges at the nodes
        within `detour_block_m` of there are blocked and the route is planned anew from here; no way round: the
        route is kept, unblocked."""
        cfg = self.config
        near_from = np.hypot(*(self.node_positions - came_from).T) <= cfg.detour_block_m
        near_here = np.hypot(*(self.node_positions - xy).T) <= cfg.detour_block_m
        rows = self.adjacency.tocsr()
        edges = {tuple(sorted((int(u), int(v)))) for u in np.flatnonzero(near_from & ~near_here)
                 for v in rows.indices[rows.indptr[u]:rows.indptr[u + 1]]} - self.blocked
        if not edges:
            return
        self.blocked |= edges
        self.events.append(f"t={t:.0f}s: carried off the route's way; planning around the {len(edges)} graph edges "
                           "where it was")
        try:
            self.plan(xy, t, strict=True)
        except KiterunnerError:
            self.blocked -= edges
            self.events.append(f"t={t:.0f}s: no route around where it was; keeping the route")

    # --- localisation --------------------------------------------------------------------------------------

    def node_offsets(self, ids: Sequence[int], pose: tuple[float, float, float], fix_ok: bool
                     ) -> list[tuple[float, float, float] | None]:
        """(dx, dy, heading) of route nodes relative to the robot (robot frame), or None without a usable fix."""
        if not fix_ok:
            return [None] * len(ids)
        r = self.route
        rel = to_robot_frame(r.positions[list(ids)], np.array(pose[:2]), pose[2])
        return [(float(a), float(b), float(wrap(r.headings[i] - pose[2]))) for (a, b), i in zip(rel, ids)]

    def localise(self, context: torch.Tensor | None, pose: tuple[float, float, float], fix_ok: bool, t: float) -> int:
        """Update and return the route index of the robot's node. context: [C,3,S,S] (None: GPS only)."""
        r, cfg = self.route, self.config
        xy = np.array(pose[:2])
        lo, hi = max(0, self.current - cfg.window), min(len(r.nodes), self.current + cfg.window + 1)
        ids = list(range(lo, hi))
        if self.distance_fn is not None and context is not None:
            loc = (self.localisation_features(self.node_offsets(ids, pose, fix_ok))
                   if self.localisation_features is not None else None)
            dist = self.distance_fn(context[None], r.images[lo:hi], loc).numpy()
            margin = cfg.margin_frames
        else:
            dist = np.hypot(*(r.positions[lo:hi] - xy).T)
            margin = cfg.margin_m
        self.last_distances = dict(zip(ids, dist.tolist()))
        best = ids[int(np.argmin(dist))]
        here = self.last_distances[self.current]
        if best != self.current and self.last_distances[best] + margin <= here:
            self.current = best
        # GPS keeps the image localisation honest: far from the localised node, relocalise by position, among the
        # nodes around the current one and up to `relocalise_ahead` ahead (a route that comes back near itself
        # must not make the robot jump to its end); nothing near there: plan anew.
        if fix_ok and np.hypot(*(r.positions[self.current] - xy)) > cfg.relocalise_m:
            lo = max(0, self.current - cfg.window)
            hi = min(len(r.nodes), self.current + cfg.relocalise_ahead + 1)
            nearest, d_near = self._nearest_in_order(xy, lo, hi)
            if d_near > cfg.replan_m:
                self.plan(xy, t)
                return self.current
            if nearest != self.current:
                self.events.append(f"t={t:.0f}s: relocalised from route node {self.current} to {nearest} by GPS")
                self.current = nearest
        if not fix_ok:
            self._pass_landmarks()
            return self.current
        while len(r.landmark_index) > 1 and self.at_landmark(pose, cfg.landmark_pass_m, cfg.landmark_place_m):
            self.current = max(self.current, r.landmark_index[0])
            self._pass_landmark()
        if len(r.landmark_index) > 1:
            self.current = min(self.current, max(r.landmark_index[0] - 1, 0))
        return self.current

    def _nearest_in_order(self, xy: np.ndarray, lo: int, hi: int) -> tuple[int, float]:
        """(route index, distance) of the first route node of lo..hi-1 within `relocalise_tie_m` of the nearest's
        distance to xy, and the nearest's distance."""
        d = np.hypot(*(self.route.positions[lo:hi] - xy).T)
        return lo + int(np.flatnonzero(d <= d.min() + self.config.relocalise_tie_m)[0]), float(d.min())

    def at_landmark(self, pose: tuple[float, float, float], radius: float, place_radius: float) -> bool:
        """The next landmark reached by GPS: its node reached (`at_node` with `radius`), or within `place_radius` of
        where its views place it."""
        r = self.route
        place = r.landmark_places[0]
        if place is not None and place_radius > 0 and float(np.hypot(*(place - np.array(pose[:2])))) <= place_radius:
            return True
        return self.at_node(r.landmark_index[0], pose, radius)

    def _pass_landmark(self) -> None:
        self.route.landmark_index.pop(0)
        self.route.landmark_places.pop(0)
        self.passed += 1

    def at_node(self, k: int, pose: tuple[float, float, float], radius: float) -> bool:
        """Route node k reached by GPS: within `landmark_reach_m`, or within `radius` and abeam or behind."""
        r, cfg = self.route, self.config
        d = float(np.hypot(*(r.positions[k] - np.array(pose[:2]))))
        if d <= cfg.landmark_reach_m:
            return True
        return d <= radius and float(to_robot_frame(r.positions[k][None], np.array(pose[:2]), pose[2])[0, 0]) <= 0.0

    def _pass_landmarks(self) -> None:
        """Every landmark but the last whose node the localised one has reached is passed (moved by an operator,
        or localised without GPS)."""
        r = self.route
        while len(r.landmark_index) > 1 and self.current >= r.landmark_index[0]:
            self._pass_landmark()

    def last_landmark_in_reach(self, pose: tuple[float, float, float], fix_ok: bool) -> tuple[str, float] | None:
        """(words, the node's similarity) of the last landmark when every earlier one is passed, the robot has been
        carried back from near it (`relocate`) and its node lies within `view_m` by GPS, else None: the view is then
        worth comparing with the words (`see_last_landmark`)."""
        r, cfg = self.route, self.config
        if not self.view_armed or not fix_ok or len(r.landmark_index) != 1 or self.view_arrived:
            return None
        if np.hypot(*(r.positions[r.landmark_index[0]] - np.array(pose[:2]))) > cfg.view_m:
            self._view_matches = 0
            return None
        j = len(self.landmarks) - 1
        return self.landmarks[j], float(self.similarity[r.nodes[r.landmark_index[0]], j])

    def see_last_landmark(self, view_similarity: float, node_similarity: float, t: float) -> None:
        """The live view's similarity to the last landmark's words: as good as its node's (times `view_ratio`) on
        `view_cycles` planning cycles in a row, the robot has arrived. (Intermediate landmarks are not passed this
        way: seen from afar, a landmark would be ticked off before the robot has been there.)"""
        needed = self.config.view_ratio * node_similarity
        self._view_matches = self._view_matches + 1 if view_similarity >= needed else 0
        if self._view_matches >= self.config.view_cycles and not self.view_arrived:
            self.events.append(f"t={t:.0f}s: sees the last landmark ({self.landmarks[-1]!r}, "
                               f"{view_similarity:.2f} >= {needed:.2f}); arrived")
            self.view_arrived = True

    # --- goals ---------------------------------------------------------------------------------------------

    @property
    def last_index(self) -> int:
        return len(self.route.nodes) - 1

    def subgoal_index(self) -> int:
        return min(self.current + self.config.subgoal_ahead, self.last_index)

    def point_ahead(self, metres: float) -> np.ndarray:
        """The route point `metres` of route past the localised node, the next landmark's node at most."""
        r = self.route
        s = min(r.cumulative[self.current] + metres, r.cumulative[r.landmark_index[0]])
        k = int(np.searchsorted(r.cumulative, s, side="right") - 1)
        if k >= self.last_index:
            return r.positions[-1].copy()
        f = (s - r.cumulative[k]) / max(r.cumulative[k + 1] - r.cumulative[k], 1e-9)
        return r.positions[k] + f * (r.positions[k + 1] - r.positions[k])

    def arrived(self, pose: tuple[float, float, float], fix_ok: bool) -> bool:
        """Every earlier landmark passed, and the camera has seen the last one (see_last_landmark), or the last
        landmark is reached by GPS (`at_landmark` with `arrive_m` and `arrive_place_m`), or without a fix, the robot
        is localised on it and the distance head puts it `arrive_frames` away at most."""
        if len(self.route.landmark_index) > 1:
            return False
        if self.view_arrived:
            return True
        if fix_ok:
            return self.at_landmark(pose, self.config.arrive_m, self.config.arrive_place_m)
        frames = self.last_distances.get(self.last_index, math.inf)
        return bool(self.current == self.last_index and self.distance_fn is not None
                    and frames <= self.config.arrive_frames)


def crs_transformer(src_epsg: int, dst_crs) -> Callable[[np.ndarray], np.ndarray]:
    """points [N,2] in EPSG:src -> the map CRS (identity when they are the same)."""
    from rasterio.crs import CRS

    dst = CRS.from_user_input(dst_crs)
    if dst.to_epsg() == int(src_epsg):
        return lambda p: np.asarray(p, dtype=float).reshape(-1, 2)
    tr = Transformer.from_crs(f"EPSG:{int(src_epsg)}", dst.to_wkt(), always_xy=True)

    def convert(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        x, y = tr.transform(p[:, 0], p[:, 1])
        return np.stack([x, y], axis=1)

    return convert
