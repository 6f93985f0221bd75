"""Recorded pedestrian tracks: the ETH and UCY scenes, read strictly (issue 22, item 1).

Beyond the paper.  Five recorded scenes of people walking ship with the package under
``ellipse_planner/data/pedestrians/`` (their README gives the provenance, the citations and
the licence): ETH's ``biwi_eth`` and ``biwi_hotel`` (Pellegrini et al., ICCV 2009) and UCY's
``crowds_zara01``, ``crowds_zara02`` and ``students001`` (Lerner et al., Eurographics 2007),
as the Trajectron++ repository redistributes them.  :data:`SCENES` maps the short names
``eth``, ``hotel``, ``zara01``, ``zara02`` and ``students001`` to those files, and
:func:`load_tracks` reads a scene by name or any file of the same format.

A caveat on ``eth``: at 0.4 s a frame its people walk at a median 2.45 m/s (the other four
scenes: 0.5-1.3 m/s).  The original ETH annotation numbers its frames in steps of 6, not 10
(issues agrimgupta92/sgan#84, StanfordASL/Trajectron-plus-plus#67); this file is the one the
field's ETH/UCY results were computed on, so it is kept as it is, on the same clock.

The format
----------
One observation a line, ``frame  person_id  x  y``, separated by tabs (any run of spaces
and tabs is accepted), with x and y in metres in the scene's world frame.  Frames are
numbered in steps of :data:`FRAME_STEP` (10) at :data:`FRAME_RATE` (25) numbers a second, so
an observation's time is ``t = frame / 25`` [s] and consecutive annotated frames are
:data:`DT` = 0.4 s apart.  Frame numbers and ids are integers, also when written ``780.0``.

The reader is as strict as the scenario reader (:mod:`ellipse_planner.scenario`): the first
problem raises :class:`TrackError` with one line ``FILE: line N: problem``, for

* a line without exactly four fields, a field that is not a decimal number (``nan``,
  ``inf``, ``0x1p3`` and ``1_000`` included), a non-integer frame or id, a number above
  :data:`~ellipse_planner.checks.MAX_MAGNITUDE` (1e6) in magnitude;
* a frame smaller than the frame of the line before (frames must not decrease in file
  order: the files list a frame's people together, frame after frame);
* the same id twice in one frame (the message names the line of the first).

Since frames never decrease and never repeat an id, each person's frames increase
strictly in file order.  Blank lines are skipped (they count for the line numbers), and a
UTF-8 byte-order mark is ignored.  A file that is missing, unreadable, not UTF-8, larger
than :data:`MAX_TRACK_BYTES` or without any observation is refused the same way.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from importlib import resources
from typing import NamedTuple

import numpy as np

from .checks import MAX_MAGNITUDE, check_count, real_array

__all__ = [
    "DT",
    "FRAME_RATE",
    "FRAME_STEP",
    "MAX_TRACK_BYTES",
    "SCENES",
    "Track",
    "TrackError",
    "Tracks",
    "load_tracks",
    "scene_path",
]

#: Short scene name -> file name under ``ellipse_planner/data/pedestrians/``.
SCENES = {
    "eth": "biwi_eth.txt",
    "hotel": "biwi_hotel.txt",
    "zara01": "crowds_zara01.txt",
    "zara02": "crowds_zara02.txt",
    "students001": "students001.txt",
}

FRAME_RATE = 25.0  # [1/s] frame numbers per second: t = frame / FRAME_RATE
FRAME_STEP = 10  # frame numbers between consecutive annotated frames
DT = FRAME_STEP / FRAME_RATE  # [s] 0.4 s between consecutive annotated frames
MAX_TRACK_BYTES = 64 * 2**20  # [bytes] the largest file load_tracks reads (64 MiB)

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_LINE = re.compile(rf"[ \t]*{_NUMBER}(?:[ \t]+{_NUMBER}){{3}}[ \t]*")
_FIELD = re.compile(_NUMBER)
_FIELDS = ("frame", "id", "x", "y")


class TrackError(ValueError):
    """A missing, unreadable or malformed track file, or an unknown scene; one line.

    The message reads ``FILE: line N: problem`` (``FILE: problem`` for the file as a whole);
    ``source`` (the file) and ``line`` (1-based, or None) are attributes too.
    """

    def __init__(self, message, *, source=None, line=None):
        super().__init__(" ".join(str(message).splitlines()))
        self.source = source
        self.line = line


class Track(NamedTuple):
    """One person's observations: ``(id, times, xy)``, so ``pid, t, xy = track`` works."""

    id: int
    times: np.ndarray  # (n,) [s], strictly increasing
    xy: np.ndarray  # (n, 2) [m]


@dataclass(frozen=True, eq=False)
class Tracks:
    """Every person of a recording: observations sorted by person, then frame.

    Build one with :func:`load_tracks`, or directly from arrays (any row order: they are
    sorted; a person twice in one frame, a non-integer frame or id, or a non-finite or
    absurd position raises ValueError).

    Attributes
    ----------
    name : str
        The scene's short name, or the file's path as given.
    path : str
        The file read (``""`` for tracks built in Python).
    frame : ndarray of int64, shape (N,)
        Frame numbers of the observations.
    id : ndarray of int64, shape (N,)
        Person ids of the observations.
    xy : ndarray of float, shape (N, 2)
        Positions [m].

    The arrays are read-only.  ``times`` is ``frame / FRAME_RATE`` [s]; ``people`` a tuple
    of :class:`Track` sorted by id, ``tracks[pid]`` one of them, ``len(tracks)`` the number
    of people and ``iter(tracks)`` goes over ``people``.
    """

    name: str
    path: str
    frame: np.ndarray
    id: np.ndarray
    xy: np.ndarray
    _offsets: np.ndarray = field(init=False, repr=False)
    _people: tuple = field(init=False, repr=False)
    _index: dict = field(init=False, repr=False)
    _times: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        frame = _integers("Tracks.frame", self.frame)
        pid = _integers("Tracks.id", self.id)
        xy = real_array("Tracks.xy", self.xy)
        if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] != frame.size:
            raise ValueError(f"Tracks.xy must have shape ({frame.size}, 2), one (x, y) per "
                             f"frame (got {xy.shape})")
        if pid.size != frame.size:
            raise ValueError(f"Tracks.id must have one entry per frame ({frame.size}), "
                             f"got {pid.size}")
        if frame.size == 0:
            raise ValueError("Tracks: no observations")
        if not np.isfinite(xy).all() or (np.abs(xy) > MAX_MAGNITUDE).any():
            raise ValueError(f"Tracks.xy must be finite and at most {MAX_MAGNITUDE:g} in "
                             f"magnitude")
        order = np.lexsort((frame, pid))
        frame, pid, xy = frame[order], pid[order], np.array(xy[order], dtype=float)
        same = pid[1:] == pid[:-1]
        # a person's frames must increase strictly: after sorting, a repeat is a duplicate
        repeat = np.flatnonzero(same & (frame[1:] == frame[:-1]))
        if repeat.size:
            i = repeat[0] + 1
            raise ValueError(f"Tracks: person {pid[i]} appears twice in frame {frame[i]}")
        for arr in (frame, pid, xy):
            arr.setflags(write=False)
        offsets = np.flatnonzero(np.concatenate(([True], ~same, [True])))
        times = frame / FRAME_RATE
        times.setflags(write=False)
        people = tuple(Track(int(pid[lo]), times[lo:hi], xy[lo:hi])
                       for lo, hi in zip(offsets[:-1], offsets[1:], strict=True))
        for attr, value in (("frame", frame), ("id", pid), ("xy", xy), ("_offsets", offsets),
                            ("_people", people), ("_times", times),
                            ("_index", {p.id: i for i, p in enumerate(people)})):
            object.__setattr__(self, attr, value)

    # -- the people

    @property
    def people(self):
        """Every person's :class:`Track`, sorted by id."""
        return self._people

    @property
    def ids(self):
        """The person ids, sorted: int64 array."""
        return self.id[self._offsets[:-1]]

    def __len__(self):
        return len(self._people)

    def __iter__(self):
        return iter(self._people)

    def __getitem__(self, pid):
        """The :class:`Track` of person ``pid``; KeyError naming it if there is none."""
        try:
            return self._people[self._index[pid]]
        except (KeyError, TypeError):
            raise KeyError(f"no person with id {pid!r} in {self.name}") from None

    # -- time

    @property
    def times(self):
        """Observation times [s], ``frame / FRAME_RATE``, aligned with ``frame``."""
        return self._times

    @property
    def frames(self):
        """The annotated frames' times [s]: sorted, unique."""
        return np.unique(self.frame) / FRAME_RATE

    @property
    def counts(self):
        """People tracked in each of :attr:`frames`: int array aligned with it."""
        return np.unique(self.frame, return_counts=True)[1]

    @property
    def span(self):
        """``(first, last)`` observation time [s]."""
        return float(self._times.min()), float(self._times.max())

    def present(self, t):
        """The people tracked at time ``t`` [s] and where they are.

        A person is present from their first to their last observation (both included);
        in between, the position is interpolated linearly between their two observations
        around ``t`` (across a gap in their frames too).

        Parameters
        ----------
        t : float
            A time on the recording's clock [s] (``frame / 25``).

        Returns
        -------
        ids : ndarray of int64, shape (m,)
            Sorted ids of the people present.
        xy : ndarray, shape (m, 2)
            Their positions [m] at ``t``.
        """
        t = real_array("t", t)
        if t.ndim or not np.isfinite(t):
            raise ValueError(f"t must be one finite time [s] (got {t!r})")
        lo, hi = self._offsets[:-1], self._offsets[1:]
        times = self._times
        # observations at or before t, per person: one pass over all of them, no search
        upto = np.add.reduceat((times <= t).astype(np.intp), lo)
        here = (upto > 0) & (times[hi - 1] >= t)
        j = lo[here] + upto[here] - 1  # each present person's last observation <= t
        k = np.minimum(j + 1, hi[here] - 1)
        gap = times[k] - times[j]
        w = np.divide(t - times[j], gap, out=np.zeros(j.size), where=gap > 0)
        xy = self.xy[j] + w[:, None] * (self.xy[k] - self.xy[j])
        return self.id[j], xy

    def windows(self, length):
        """Every run of ``length`` consecutive annotated frames (:data:`FRAME_STEP` apart) of
        one person, sliding by one frame: the ETH/UCY protocol's person-windows.

        Parameters
        ----------
        length : int
            Frames per window, >= 1 (20 for the protocol's 8 observed + 12 predicted).

        Returns
        -------
        ids : ndarray of int64, shape (W,)
            The person of each window.
        t0 : ndarray, shape (W,)
            Each window's first time [s].
        xy : ndarray, shape (W, length, 2)
            The positions [m].
        """
        length = check_count("length", length)
        n = self.frame.size
        if n < length:
            return np.empty(0, np.int64), np.empty(0), np.empty((0, length, 2))
        # break[i]: observation i+1 does not continue observation i's person frame by frame
        brk = (np.diff(self.frame) != FRAME_STEP) | (np.diff(self.id) != 0)
        starts = np.arange(n - length + 1)
        cum = np.concatenate(([0], np.cumsum(brk)))
        ok = starts[cum[starts + length - 1] == cum[starts]]
        rows = ok[:, None] + np.arange(length)
        return self.id[ok], self._times[ok], self.xy[rows]


def _integers(name, values):
    """``values`` as a 1-d int64 array, refusing non-integers and absurd magnitudes."""
    arr = real_array(name, values)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-d array")
    bad = ~np.isfinite(arr) | (arr != np.round(arr)) | (np.abs(arr) > MAX_MAGNITUDE)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{name} must be integers of magnitude at most {MAX_MAGNITUDE:g} "
                         f"(got {arr[i]!r} at index {i})")
    return arr.astype(np.int64)


def scene_path(name):
    """The vendored file of the scene ``name`` (a key of :data:`SCENES`), as a str.

    Raises
    ------
    TrackError
        For a name that is not a key of :data:`SCENES`; the message lists them.
    """
    if not (isinstance(name, str) and name in SCENES):
        raise TrackError(f"unknown scene {name!r} (known: {', '.join(SCENES)})", source=name)
    return str(resources.files("ellipse_planner") / "data" / "pedestrians" / SCENES[name])


def load_tracks(name_or_path):
    """Read a scene's tracks: a name of :data:`SCENES` or the path of a track file.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        ``"eth"``, ``"hotel"``, ``"zara01"``, ``"zara02"``, ``"students001"`` for a vendored
        scene; anything else is a file path (write ``./eth`` for a file named ``eth``).

    Returns
    -------
    Tracks
        ``name`` is the scene's name (or the path as given), ``path`` the file read.

    Raises
    ------
    TrackError
        One line (module docstring): an unknown name that is no file either (listing the
        scenes), a missing or unreadable file, or the first bad line with its number.
    """
    if isinstance(name_or_path, str) and name_or_path in SCENES:
        name, path = name_or_path, scene_path(name_or_path)
    else:
        try:
            path = os.fsdecode(name_or_path)
        except TypeError:
            raise TrackError(f"a scene must be a name ({', '.join(SCENES)}) or a file path "
                             f"(got {type(name_or_path).__name__})") from None
        name = path
        if not os.path.exists(path):
            raise TrackError(f"{path}: no such file, and not a scene name (known: "
                             f"{', '.join(SCENES)})", source=path)
    frame, pid, xy = _read(path)
    return Tracks(name=name, path=path, frame=frame, id=pid, xy=xy)


def _read(path):
    """``(frame, id, xy)`` of a track file, in file order, or the TrackError of its first
    problem."""
    def fail(problem, line=None):
        where = f"{path}: line {line}" if line else path
        raise TrackError(f"{where}: {problem}", source=path, line=line)

    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_TRACK_BYTES + 1)
    except OSError as err:
        fail(f"cannot read file ({err.strerror or err})")
    if len(raw) > MAX_TRACK_BYTES:
        fail(f"too large for a track file (over {MAX_TRACK_BYTES} bytes)")
    try:
        text = raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as err:
        fail(f"not UTF-8 text ({err.reason})", raw[:err.start].count(b"\n") + 1)
    lines = [line.removesuffix("\r") for line in text.split("\n")]
    good = np.array([_LINE.fullmatch(line) is not None for line in lines], dtype=bool)
    blank = np.array([not line.strip() for line in lines], dtype=bool)
    bad = np.flatnonzero(~good & ~blank)
    first_bad = int(bad[0]) if bad.size else len(lines)
    rows = np.flatnonzero(good[:first_bad])  # the lines before the first bad one
    if rows.size == 0 and first_bad == len(lines):
        fail("no observations (expected lines 'frame id x y')")
    values = np.array(" ".join(lines[i] for i in rows).split(), dtype=float).reshape(-1, 4)
    problems = []  # (row index into `rows`, problem)

    def text(i, col):  # a field as written, for the message
        shown = lines[rows[i]].split()[col]
        return shown if len(shown) <= 40 else shown[:37] + "..."

    for col, name in enumerate(_FIELDS):
        big = np.flatnonzero(np.abs(values[:, col]) > MAX_MAGNITUDE)
        if big.size:
            problems.append((big[0], f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude "
                                     f"(got {text(big[0], col)!r})"))
    for col, name in enumerate(_FIELDS[:2]):
        frac = np.flatnonzero(values[:, col] != np.round(values[:, col]))
        if frac.size:
            problems.append((frac[0], f"{name} must be an integer (got "
                                      f"{text(frac[0], col)!r})"))
    frame, pid = values[:, 0], values[:, 1]
    down = np.flatnonzero(frame[1:] < frame[:-1])
    if down.size:
        i = down[0] + 1
        problems.append((i, f"frame {frame[i]:g} after frame {frame[i - 1]:g} on line "
                            f"{rows[i - 1] + 1}: frames must not decrease"))
    order = np.lexsort((np.arange(frame.size), pid, frame))
    twice = np.flatnonzero((frame[order][1:] == frame[order][:-1])
                           & (pid[order][1:] == pid[order][:-1]))
    if twice.size:
        later = order[twice + 1]
        j = int(np.argmin(later))
        i, first = later[j], order[twice[j]]
        problems.append((i, f"person {pid[i]:g} twice in frame {frame[i]:g} (first on line "
                            f"{rows[first] + 1})"))
    if problems:
        i, problem = min(problems, key=lambda p: p[0])
        fail(problem, int(rows[i]) + 1)
    if bad.size:
        fail(_line_problem(lines[first_bad]), first_bad + 1)
    return frame, pid, values[:, 2:]


def _line_problem(line):
    """What is wrong with a line that is not four decimal numbers."""
    fields = line.split()
    if len(fields) != 4:
        return f"expected 4 fields 'frame id x y', got {len(fields)}"
    for name, text in zip(_FIELDS, fields, strict=True):
        if _FIELD.fullmatch(text) is None:
            shown = text if len(text) <= 40 else text[:37] + "..."
            if shown.lower().lstrip("+-") in ("nan", "inf", "infinity"):
                return f"{name} must be a finite number (got {shown!r})"
            return f"{name} is not a decimal number (got {shown!r})"
    return "fields must be separated by spaces or tabs"
