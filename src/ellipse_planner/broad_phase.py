"""Broad phase: which moving boxes can meet which query boxes, chunk by chunk of time.

Collision tests on a time grid (the objective's CF, certify's refinement, the Monte Carlo
study) are cheap per pair but dense over (paths x obstacles x samples); most pairs are far
apart.  Cut the grid into ``C`` chunks; give every item (an obstacle) and every query (a
path, a run) an axis-aligned rectangle per chunk that contains it over that chunk.  Only the
(query, chunk, item) triples whose rectangles meet (closed intervals) need the exact test.
:class:`ChunkBroadPhase` lists exactly those triples, so a caller's result does not depend on
how they were found:

- few items (``O <= dense_below``): the dense test over ``(Q, C, O)`` (no set-up, and the
  fastest for the paper's five obstacles);
- many items: a sort-and-sweep on x per chunk.  Each chunk's items are sorted by ``xmin``,
  with the running maximum of their ``xmax``; a query's candidates are the contiguous run of
  items with ``xmin <= query xmax`` after the last one whose running ``xmax`` is below the
  query's ``xmin`` (two binary searches, one ``searchsorted`` call for every query and
  chunk at once), and the exact rectangle test then runs on those candidates only.  The
  cost grows with the items near each query in x, not with all of them.

The binary searches run on integer keys (chunk index in the high bits, a monotone
quantisation of the coordinate below): quantising with one non-decreasing map can only add
candidates, never lose one, and the exact test removes the additions.

Triples come out ordered by query, then chunk (the items of one (query, chunk) adjacent, in
no particular order), which is what a per-(query, chunk) reduction over items needs.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DENSE_BELOW", "ChunkBroadPhase"]

#: Up to this many items the dense test is used (measured: below it the sweep's fixed cost
#: does not pay).
DENSE_BELOW = 20

_KEY_BITS = 31  # quantisation levels of the coordinate: 2**31, below the chunk index


class ChunkBroadPhase:
    """Items' rectangles per chunk, ready for :meth:`pairs`.

    Parameters
    ----------
    xmin, xmax, ymin, ymax : array_like (O, C)
        Item ``o``'s rectangle over chunk ``c`` [length], finite, ``min <= max``.
    dense_below : int
        Item count up to which :meth:`pairs` uses the dense test.
    """

    def __init__(self, xmin, xmax, ymin, ymax, *, dense_below=DENSE_BELOW):
        xmin, xmax, ymin, ymax = (np.asarray(a, dtype=float) for a in (xmin, xmax, ymin, ymax))
        self.n_items, self.n_chunks = xmin.shape
        self.dense = self.n_items <= dense_below
        if self.dense:
            # (C, O) so that the dense test (Q, C, O) is contiguous, ordered as the output.
            self._rect = tuple(np.ascontiguousarray(a.T) for a in (xmin, xmax, ymin, ymax))
            return
        C = self.n_chunks
        order = np.argsort(xmin, axis=0, kind="stable")  # (O, C): per chunk, by xmin
        cols = np.arange(C)
        sort = lambda a: a[order, cols].T  # (C, O) in each chunk's sorted order  # noqa: E731
        sxmin, sxmax, symin, symax = sort(xmin), sort(xmax), sort(ymin), sort(ymax)
        reach = np.maximum.accumulate(sxmax, axis=1)  # running max of xmax, non-decreasing
        lo = float(min(xmin.min(), xmax.min()))
        hi = float(max(xmin.max(), xmax.max()))
        self._x0 = lo
        self._scale = float(2**_KEY_BITS - 1) / (hi - lo) if hi > lo else 0.0
        base = (np.arange(C, dtype=np.int64) << _KEY_BITS)[:, None]
        self._key_xmin = (base + self._quantise(sxmin)).ravel()
        self._key_reach = (base + self._quantise(reach)).ravel()
        self._base = base[:, 0]
        self._item = order.T.ravel()  # (C O,) item index at each sorted position
        self._sorted = tuple(a.ravel() for a in (sxmin, sxmax, symin, symax))

    def _quantise(self, v):
        """A non-decreasing map of coordinates to ``0 .. 2**31 - 1`` (int64)."""
        q = np.floor((np.asarray(v, dtype=float) - self._x0) * self._scale)
        return np.clip(q, 0, 2**_KEY_BITS - 1).astype(np.int64)

    def pairs(self, xmin, xmax, ymin, ymax):
        """Triples ``(q, c, o)`` of queries, chunks and items whose rectangles meet.

        ``xmin ... ymax`` are the queries' rectangles, ``(Q, C)`` each.  Returns three int
        arrays, ordered by ``q`` then ``c``; exactly the triples where
        ``xmax_q >= xmin_o``, ``xmin_q <= xmax_o`` and the same in y (the dense test's).
        """
        if self.dense:
            oxmin, oxmax, oymin, oymax = self._rect
            near = ((xmax[:, :, None] >= oxmin) & (xmin[:, :, None] <= oxmax)
                    & (ymax[:, :, None] >= oymin) & (ymin[:, :, None] <= oymax))
            return np.nonzero(near)
        Q, C = xmin.shape
        base = self._base
        first = np.searchsorted(self._key_reach, (base + self._quantise(xmin)).ravel(),
                                side="left")
        last = np.searchsorted(self._key_xmin, (base + self._quantise(xmax)).ravel(),
                               side="right")
        count = np.maximum(last - first, 0)
        total = int(count.sum())
        if total == 0:
            empty = np.empty(0, dtype=np.intp)
            return empty, empty, empty
        # Candidate positions: first[j], first[j] + 1, ... for every query-chunk j.
        qc = np.repeat(np.arange(Q * C), count)
        ends = np.cumsum(count)
        pos = np.arange(total) - np.repeat(ends - count - first, count)
        sxmin, sxmax, symin, symax = self._sorted
        j = qc
        keep = ((xmax.ravel()[j] >= sxmin[pos]) & (xmin.ravel()[j] <= sxmax[pos])
                & (ymax.ravel()[j] >= symin[pos]) & (ymin.ravel()[j] <= symax[pos]))
        qc, pos = qc[keep], pos[keep]
        q, c = np.divmod(qc, C)
        return q, c, self._item[pos]
