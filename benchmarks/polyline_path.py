"""A space-time polyline ``[[t, x, y], ...]`` as a path: what a sampling planner returns.

OMPL (``bench_ompl.py``) plans in ``(x, y, t)`` and returns its path as a list of vertices
joined by straight segments.  :class:`PolylinePath` gives that list the few things a checker
needs: positions at any time, a bound on speed and the length.  It needs no OMPL:
:class:`PolylineFamily` presents it through the package's path-family interface, so
``certify`` checks OMPL's paths exactly as it checks ours.

Conventions (those of ``ellipse_planner.SplinePath``): the robot starts at the first vertex
at ``t[0]``, moves at constant velocity along each segment, reaches the last vertex at the
arrival time ``t_goal`` and waits there afterwards.  Before ``t[0]`` it is at the first
vertex.
"""

from __future__ import annotations

import numpy as np

from ellipse_planner import PathFamily

__all__ = ["PolylineFamily", "PolylinePath"]


class PolylinePath:
    """A piecewise-linear path in space-time.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
        Rows ``[t, x, y]``: time [s] and position [length], ``n >= 1``.  Times must be finite
        and non-decreasing; two vertices may share a time only if they share the position
        (an instantaneous jump would need infinite speed).

    Attributes
    ----------
    t : ndarray (n,)
        Vertex times [s].
    xy : ndarray (n, 2)
        Vertex positions [length].
    t_goal : float
        Arrival time [s]: the last vertex's time, after which the robot waits.
    start, goal : ndarray (2,)
        First and last vertex positions [length].

    Raises
    ------
    ValueError
        If ``vertices`` is not an (n, 3) array of finite numbers with non-decreasing times, or
        has a jump (two positions at one time).
    """

    def __init__(self, vertices):
        v = np.asarray(vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] < 1:
            raise ValueError(f"vertices must have shape (n, 3) with n >= 1 (got {v.shape})")
        if not np.all(np.isfinite(v)):
            raise ValueError("vertices must be finite")
        dt = np.diff(v[:, 0])
        if np.any(dt < 0):
            raise ValueError("vertex times must be non-decreasing")
        step = np.hypot(*np.diff(v[:, 1:], axis=0).T)
        if np.any((dt == 0) & (step > 0)):
            raise ValueError("two vertices at one time must be at one position (no jumps)")
        self.t = v[:, 0].copy()
        self.xy = v[:, 1:].copy()
        self.t_goal = float(self.t[-1])
        self.start = self.xy[0].copy()
        self.goal = self.xy[-1].copy()
        self._step = step  # segment lengths [length]
        self._dt = dt      # segment durations [s]

    @property
    def vertices(self):
        """The rows ``[t, x, y]`` as an (n, 3) array (a copy)."""
        return np.column_stack([self.t, self.xy])

    def positions(self, t):
        """Positions ``(T, 2)`` [length] at times ``t`` [s] (any shape, flattened).

        Linear interpolation between vertices; the first vertex before ``t[0]`` and the last
        one (waiting at the goal) after ``t_goal``.
        """
        t = np.asarray(t, dtype=float).ravel()
        if self.t.size == 1:
            return np.broadcast_to(self.xy[0], (t.size, 2)).copy()
        # np.interp holds the end values outside [t[0], t[-1]]: exactly the waits above.  At a
        # repeated vertex time both vertices share the position, so either side is right.
        return np.column_stack([np.interp(t, self.t, self.xy[:, 0]),
                                np.interp(t, self.t, self.xy[:, 1])])

    def speed_bound(self):
        """Largest segment speed [length/s]: the exact top speed of the path (0 if it waits).

        A polyline moves at constant velocity on each segment, so this is a rigorous bound on
        the speed at every time, which is what a Lipschitz-type certificate needs.
        """
        moving = self._dt > 0
        if not moving.any():
            return 0.0
        return float(np.max(self._step[moving] / self._dt[moving]))

    def length(self):
        """Length of the path in the plane [length] (the waits add nothing)."""
        return float(self._step.sum())

    def __repr__(self):
        return (f"PolylinePath({self.t.size} vertices, length {self.length():.4f}, "
                f"t_goal {self.t_goal:.3f} s)")


class PolylineFamily(PathFamily):
    """A :class:`PolylinePath` as a path family with no free parameters, for ``certify``.

    ``n_free = 0``: every ``x`` is the empty vector, and ``positions`` is the polyline
    whatever it is.  ``t_goal`` is the polyline's arrival, so ``certify`` proves the path on
    ``[0, t_goal]`` and the wait at the goal on ``[t_goal, horizon]``.
    """

    n_free = 0

    def __init__(self, polyline):
        self.polyline = polyline
        self.start, self.goal = polyline.start, polyline.goal
        self.t_goal = max(polyline.t_goal, 1e-9)

    def bounds(self, domain):
        return []

    def positions(self, x, t):
        rows = self.check_x(x).shape[0]
        return np.broadcast_to(self.polyline.positions(t), (rows, np.size(t), 2)).copy()

    def speed_bound(self, x):
        return np.full(self.check_x(x).shape[0], self.polyline.speed_bound())

    def length(self, x):
        return np.full(self.check_x(x).shape[0], self.polyline.length())
