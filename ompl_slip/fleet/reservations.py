"""Space-time reservations on a time grid, and the earliest schedule of a fixed path among them.

Pure numpy (and SciPy's k-d tree), no OMPL. Time is a grid of step ``dt`` (s) from 0. A
*track* is a rover's position at every grid time of its plan (an (T, 2) array); after its last
grid time it stands at its last position forever (a finished rover is a reservation too).

**Why the grid is enough.** A rover moves at most ``v_max`` m/s, so between two grid times it
stays within ``v_max dt / 2`` of its position at the nearer one, and two rovers on the same grid
change their distance by at most ``v_max dt`` between the grid time nearest an instant and that
instant. Keeping every pair at least ``clearance = separation + v_max dt`` apart at the grid times
therefore keeps them at least ``separation`` apart at every instant (:func:`clearance`).

**The schedule of a path** (:func:`earliest_schedule`; the path-velocity decomposition of Kant &
Zucker 1986 with stop-and-go speed). A rover's chain of legs is sampled every ``dt`` of its own
driving time; in one grid step it either advances one sample (driving exactly as planned) or
stands at its sample (a zero-speed control, allowed where ``wait_ok``). The set of samples it can
be at is propagated over the grid, each step refusing samples within the clearance of a track at
that time; the first grid time at which the chain's last sample is reachable and stays clear of
every track forever is the earliest arrival, and walking back gives the waits. The search is
exact on the grid: when every track has ended the world is static, so a chain not finished
``len(chain)`` steps after the last track ends never finishes (the horizon).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ompl_slip.motion.rover import Rover, arc_displacement, body_velocity
from ompl_slip.motion.trajectory import simulate

__all__ = ["Reservations", "Schedule", "clearance", "earliest_schedule", "grid_samples", "insert_waits",
           "poses_at"]


def clearance(separation: float, v_max: float, dt: float) -> float:
    """Least distance (m) two rovers' centres keep at the grid times so that they stay
    ``separation`` (m) apart at every instant: ``separation + v_max dt`` (module docstring)."""
    return separation + v_max * dt


def poses_at(start, controls, durations, rover: Rover, times) -> np.ndarray:
    """Exact poses ``(x, y, yaw)`` at ``times`` (s from the path's start) of the ideal motion
    (Eq. 14: exact arcs) of ``controls`` (rad/s) held for ``durations`` (s) from ``start``.
    Times before 0 give the start, times after the end the last pose."""
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    durations = np.asarray(durations, dtype=float).reshape(-1)
    times = np.asarray(times, dtype=float)
    if len(durations) == 0:
        return np.tile(np.asarray(start, dtype=float)[:3], (times.size, 1))
    _, ends = simulate(start, controls, durations, rover, dt=max(float(durations.max()), 1e-6) + 1.0)
    seg_start = np.vstack([np.asarray(start, dtype=float)[None, :3], ends[:-1]])
    cum = np.concatenate([[0.0], np.cumsum(durations)])
    t = np.clip(times, 0.0, cum[-1])
    seg = np.clip(np.searchsorted(cum, t, side="right") - 1, 0, len(durations) - 1)
    tau = t - cum[seg]
    v, w = body_velocity(controls[seg, 0], controls[seg, 1], rover.wheel_radius, rover.track)
    yaw0 = seg_start[seg, 2]
    dx, dy = arc_displacement(yaw0, v, np.zeros_like(v), w, tau)
    yaw = np.arctan2(np.sin(yaw0 + w * tau), np.cos(yaw0 + w * tau))
    return np.column_stack([seg_start[seg, 0] + dx, seg_start[seg, 1] + dy, yaw])


def grid_samples(start, controls, durations, rover: Rover, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A leg sampled every ``dt`` s of its driving time, and at its end.

    Returns ``(tau, poses)``: the path times ``0, dt, ..., (m - 1) dt, T`` with ``m =
    ceil(T / dt)`` (one sample at 0 for a leg of no motion) and the exact poses there. One grid
    step moves the rover from one sample to the next; the last step is shorter than ``dt`` (the
    rover arrives early and stands).
    """
    total = float(np.sum(durations))
    m = int(math.ceil(total / dt - 1e-9)) if total > 0.0 else 0
    tau = np.append(np.arange(m) * dt, total) if m > 0 else np.zeros(1)
    return tau, poses_at(start, controls, durations, rover, tau)


def insert_waits(states, controls, durations, rover: Rover, waits) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path with a stand (zero wheel speeds) of ``w`` s at path time ``tau`` for each
    ``(tau, w)`` in ``waits``; a control is split where a stand falls inside it (its arc is
    unchanged: the two pieces are the same arc), and the new state there is the exact pose.

    Returns ``(states, controls, durations)`` as a plan's arrays.
    """
    states = np.asarray(states, dtype=float).reshape(-1, 3)
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    durations = np.asarray(durations, dtype=float).reshape(-1)
    waits = sorted((float(t), float(w)) for t, w in waits if w > 0.0)
    if not waits:
        return states, controls, durations
    cum = np.concatenate([[0.0], np.cumsum(durations)])
    split_at = poses_at(states[0], controls, durations, rover, [t for t, _ in waits])
    out_s, out_c, out_d = [states[0]], [], []
    wi = 0
    eps = 1e-9
    for k, (c, d) in enumerate(zip(controls, durations)):
        t_at = cum[k]
        while wi < len(waits) and waits[wi][0] <= t_at + eps:          # a stand at this control's start
            out_c.append((0.0, 0.0)); out_d.append(waits[wi][1]); out_s.append(out_s[-1]); wi += 1
        while wi < len(waits) and waits[wi][0] < cum[k + 1] - eps:     # a stand inside: split the control
            tau = waits[wi][0]
            out_c.append(c); out_d.append(tau - t_at); out_s.append(split_at[wi])
            out_c.append((0.0, 0.0)); out_d.append(waits[wi][1]); out_s.append(split_at[wi])
            t_at = tau
            wi += 1
        out_c.append(c); out_d.append(cum[k + 1] - t_at); out_s.append(states[k + 1])
    while wi < len(waits):                                                 # stands at the end
        out_c.append((0.0, 0.0)); out_d.append(waits[wi][1]); out_s.append(out_s[-1]); wi += 1
    return np.array(out_s), np.array(out_c).reshape(-1, 2), np.array(out_d)


@dataclass
class Reservations:
    """Tracks of the rovers already scheduled: positions at every grid time, then standing.

    Attributes
    ----------
    clearance : float, m
        Distance kept from every track at every grid time (:func:`clearance`).
    tracks : dict
        name -> (T, 2) positions at grid times 0 .. T - 1, m.
    """

    clearance: float
    tracks: dict[str, np.ndarray] = field(default_factory=dict)

    def add(self, name: str, xy: np.ndarray) -> None:
        """Reserve ``xy`` ((T, 2), m) at grid times 0 .. T - 1 and its last point forever after."""
        self.tracks[name] = np.asarray(xy, dtype=float).reshape(-1, 2)

    @property
    def horizon(self) -> int:
        """Grid steps until every track stands for good."""
        return max((len(xy) for xy in self.tracks.values()), default=0)

    def blocked(self, points: np.ndarray) -> tuple[list[np.ndarray], np.ndarray, dict[str, np.ndarray]]:
        """Where and when ``points`` ((N, 2), m) are within the clearance of a track.

        Returns
        -------
        at : list of (n_t,) int arrays
            ``at[t]``: the points blocked at grid time t by a moving track (t < horizon).
        from_t : (N,) int array
            Grid time from which each point is blocked forever by a standing track (a large
            number where never).
        stands : dict
            name -> the points its final standing position blocks.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        tree = cKDTree(points)
        h = self.horizon
        at: list[list[np.ndarray]] = [[] for _ in range(h)]
        never = np.iinfo(np.int64).max // 4
        from_t = np.full(len(points), never, dtype=np.int64)
        stands: dict[str, np.ndarray] = {}
        for name, xy in self.tracks.items():
            for t, hits in enumerate(tree.query_ball_point(xy, self.clearance)):
                if hits:
                    at[t].append(np.asarray(hits, dtype=np.int64))
            last = np.asarray(tree.query_ball_point(xy[-1], self.clearance), dtype=np.int64)
            if last.size:
                stands[name] = last
                from_t[last] = np.minimum(from_t[last], len(xy) - 1)
        return ([np.concatenate(a) if a else np.empty(0, np.int64) for a in at], from_t, stands)


    def who_blocks(self, points: np.ndarray, t: int) -> tuple[str, ...]:
        """Names of the tracks within the clearance of any of ``points`` ((n, 2), m) at grid time ``t``."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        out = []
        for name, xy in self.tracks.items():
            p = xy[min(t, len(xy) - 1)]
            if points.size and np.min(np.hypot(*(points - p).T)) < self.clearance:
                out.append(name)
        return tuple(out)


@dataclass(frozen=True)
class Schedule:
    """Outcome of :func:`earliest_schedule`.

    Attributes
    ----------
    index : (T,) int array or None
        The chain sample the rover is at at each grid time 0 .. T - 1 (it stands at the last
        one from then on); None when no schedule exists.
    reason : str
        Why there is none ("" when there is one).
    stands : tuple of str
        Tracks whose final standing position is within the clearance of the chain.
    first_blocked : int
        The first chain sample such a stand blocks (-1 when none does).
    blockers : tuple of str
        When the rover was shut in: the tracks around the samples it could still be at.
    reached : int
        The farthest chain sample it could reach (-1 with a schedule).
    """

    index: np.ndarray | None
    reason: str = ""
    stands: tuple[str, ...] = ()
    first_blocked: int = -1
    blockers: tuple[str, ...] = ()
    reached: int = -1


def earliest_schedule(chain: np.ndarray, wait_ok: np.ndarray, reservations: Reservations) -> Schedule:
    """The earliest stop-and-go schedule of a rover's chain of samples among the reservations.

    Parameters
    ----------
    chain : (N, 2) array, m
        The rover's positions every grid step of its own driving (all its legs, :func:`grid_samples`).
    wait_ok : (N,) bool array
        Where it may stand (the risk of standing there is below 1).
    reservations : Reservations

    Returns
    -------
    Schedule
        The rover's sample at every grid time until it stands at the chain's end, clear of every
        track at every grid time (module docstring); or why none exists.
    """
    chain = np.asarray(chain, dtype=float).reshape(-1, 2)
    n = len(chain)
    wait_ok = np.asarray(wait_ok, dtype=bool)
    at, from_t, stands = reservations.blocked(chain)
    stand_names = tuple(stands)
    first = min((int(v.min()) for v in stands.values()), default=-1)

    def none(reason: str, blockers: tuple[str, ...] = (), reached: int = 0) -> Schedule:
        return Schedule(None, reason, stand_names, first, blockers, reached)

    h = reservations.horizon
    if from_t[0] == 0 or (h and 0 in at[0]):
        return none("its start is within the clearance of another rover at t = 0")
    if from_t[-1] <= 0:
        return none("its last goal is within the clearance of another rover standing there")
    free = np.ones(n, dtype=bool)
    reach = np.zeros(n, dtype=bool)
    reach[0] = True
    history = [reach.copy()]
    # the last sample must stay clear from arrival on: after the last moving track is past it
    end_clear_from = max((t for t in range(h) if (n - 1) in set(at[t].tolist())), default=-1) + 1
    for t in range(1, h + n + 2):
        nxt = reach & wait_ok
        nxt[1:] |= reach[:-1]
        free[:] = from_t > t
        if t < h and at[t].size:
            free[at[t]] = False
        nxt &= free
        if not nxt.any():
            where = np.flatnonzero(reach)
            near = np.unique(np.concatenate([where, np.minimum(where + 1, n - 1)]))
            return none(f"no sample of its path is reachable and clear at t = {t} steps (every way is "
                        f"blocked by another rover)", reservations.who_blocks(chain[near], t), int(where.max()))
        history.append(nxt)
        reach = nxt
        if reach[-1] and t >= end_clear_from:
            return Schedule(_walk_back(history, wait_ok), "", stand_names, first)
    return none("it cannot reach its last goal: the way is blocked by a rover standing for good")


def _walk_back(history: list[np.ndarray], wait_ok: np.ndarray) -> np.ndarray:
    """Sample at each grid time of a schedule ending at the last sample at ``len(history) - 1``:
    advance when the previous step allows it (the stands come as early as they can)."""
    j = len(history[0]) - 1
    out = np.empty(len(history), dtype=np.int64)
    for t in range(len(history) - 1, 0, -1):
        out[t] = j
        prev = history[t - 1]
        if j > 0 and prev[j - 1]:
            j -= 1
        elif not (prev[j] and wait_ok[j]):
            raise AssertionError("schedule walk-back left the reachable set")   # cannot happen
    out[0] = j
    return out
