"""Moving elliptical obstacles with bounded uncertainty, scenario files, and the paper's example.

An obstacle has fixed semi-axes ``a``, ``b``, a nominal trajectory ``x_N(t)``, ``y_N(t)``,
``theta_N(t)`` and uncertainty bounds ``h``, ``k``, ``theta_bound`` (paper §3).  A
:class:`Scenario` adds the planning problem: domain, start, goal and horizon ``t_expt``.
:func:`paper_scenario` is the paper's example (§4.1 footnote), :func:`load_scenario` reads a
scenario from a TOML file, :func:`scenario_to_toml` writes one, and :func:`get_scenario` picks
the paper's or a file's and can override the uncertainty of every obstacle.

Trajectories
------------
:class:`Sinusoid`
    ``c0 + sum_i A_i sin(omega_i t + phi_i)``, the paper's form.
:class:`Table`
    Linear interpolation of recorded samples; the end values are held outside the range.

Both are callable, vectorized over ``t`` [s], and have ``speed_bound()``, an upper bound on
``|d/dt|`` over all ``t`` (used for continuous-time certification).

Scenario files
--------------
A scenario file is TOML, read with :mod:`tomllib` (nothing in it is ever evaluated).  Lengths
are in the domain's unit, times in [s], angles in [rad] except under keys ending in ``_deg``,
which are degrees; the objects built from a file always hold radians.  An example with one
obstacle of each kind::

    name = "three obstacles"        # optional, copied to Scenario.meta
    description = "a short note"    # optional, copied to Scenario.meta
    horizon = 10.0                  # t_expt [s], > 0
    start = [0.0, 0.0]              # [length], inside the domain (boundary included)
    goal = [1.0, 1.0]

    [domain]                        # [length], xmin < xmax and ymin < ymax
    xmin = 0.0
    xmax = 1.0
    ymin = 0.0
    ymax = 1.0

    [uncertainty]                   # optional defaults for every obstacle, each key optional
    h = 0.02                        # |x_U| <= h [length]
    k = 0.02                        # |y_U| <= k [length]
    theta_bound_deg = 10.0          # |theta_U| <= theta_bound [deg]

    [[obstacle]]                    # sinusoidal trajectory (the paper's E3)
    name = "E3"
    a = 0.04                        # semi-axes [length], >= 0, a along the ellipse's x-axis
    b = 0.12
    x = { c0 = 0.80, terms = [ { A = 0.05, omega = 1.0 } ] }
    y = { c0 = 0.80, terms = [ { A = 0.05, omega = 1.0, phi = 0.0 } ] }
    theta = { c0_deg = 45.0, terms = [ { A = 1.5, omega = 2.5 } ] }

    [[obstacle]]                    # recorded trajectory, interpolated linearly
    name = "R1"
    a = 0.05
    b = 0.03
    h = 0.0                         # overrides [uncertainty].h for this obstacle only
    [obstacle.samples]              # a sub-table of the [[obstacle]] just above
    t = [0.0, 5.0, 10.0]            # [s], strictly increasing, at least 2 samples
    x = [0.1, 0.5, 0.9]             # [length]
    y = [0.9, 0.5, 0.1]
    theta_deg = [0.0, 90.0, 180.0]  # or theta = [...] in [rad]

    [[obstacle]]                    # a prediction: uncertainty that grows with time
    name = "P1"
    a = 0.03
    b = 0.02
    x = 0.5
    y = { c0 = 0.5, terms = [ { A = 0.1, omega = 0.5 } ] }
    theta = 0.0
    [obstacle.uncertainty]          # this obstacle's own model, instead of h, k, ... above
    model = "growing"               # "bounded" (the default), "growing" or "table"
    h = 0.01                        # the bounds at t_ref [length], [length], [deg]
    k = 0.01
    theta_bound_deg = 5.0
    h_rate = 0.004                  # growth after t_ref [length/s] (default 0)
    k_rate = 0.004
    theta_bound_rate_deg = 2.0      # [deg/s] (default 0)
    t_ref = 0.0                     # [s] (default 0)
    h_max = 0.05                    # optional caps: h_max, k_max, theta_bound_max_deg

The rules:

* Top level: ``domain``, ``start``, ``goal`` and ``horizon`` are required; ``name``,
  ``description``, ``uncertainty`` and ``obstacle`` are optional.  No ``obstacle`` (or
  ``obstacle = []``) is a valid problem with zero obstacles.
* Each obstacle needs ``name`` (unique, non-empty), ``a`` and ``b``, and a trajectory: either
  all three of ``x``, ``y``, ``theta`` or ``samples``, never both.
* A coordinate ``x``, ``y`` or ``theta`` is a number (a constant) or a table with ``c0`` and
  an optional array ``terms`` of ``{ A, omega, phi }``: ``c0 + sum A sin(omega t + phi)``
  with ``A`` [length] (or [rad] for ``theta``), ``omega`` [rad/s] and ``phi`` [rad],
  optional, default 0.  For ``theta`` the constant is ``c0`` [rad] or ``c0_deg`` [deg]
  (exactly one); ``np.deg2rad`` of 45, 90 and 60 degrees is ``pi/4``, ``pi/2`` and ``pi/3``
  to the last bit, so the paper's offsets are exact.
* ``samples`` has ``t``, ``x``, ``y`` and one of ``theta`` [rad] or ``theta_deg`` [deg], all
  of the same length; see :class:`Table` for the interpolation.
* Uncertainty (:mod:`ellipse_planner.uncertainty`): ``[uncertainty]`` is the default
  model of every obstacle, ``[obstacle.uncertainty]`` an obstacle's own.  Each takes
  ``model = "bounded" | "growing" | "table"``; a table without ``model`` is ``"bounded"``, so
  files without models read as they always have.  The keys (>= 0, except ``t_ref``):

  - ``bounded``: ``h``, ``k`` [length], ``theta_bound_deg`` [deg], the paper's constants;
  - ``growing``: ``h``, ``k``, ``theta_bound_deg`` (the values at ``t_ref``), ``h_rate``,
    ``k_rate`` [length/s], ``theta_bound_rate_deg`` [deg/s] (each default 0), ``t_ref`` [s]
    (default 0) and the optional caps ``h_max``, ``k_max``, ``theta_bound_max_deg``;
  - ``table``: the arrays ``t`` [s] (strictly increasing), ``h``, ``k``,
    ``theta_bound_deg``, one value per time, interpolated linearly, held outside.

  An obstacle may instead give ``h``, ``k`` and ``theta_bound_deg`` as keys of its own (not
  with ``[obstacle.uncertainty]``): they override those of ``[uncertainty]`` (bounded or
  growing).  Keys that ``[obstacle.uncertainty]`` leaves out come from ``[uncertainty]``
  when both are the same model.  A required key given in neither place is an error (write
  0 for none).
* Validation is strict: unknown keys at every level, missing keys, wrong types (booleans and
  strings are not numbers; integers are), NaN or infinite numbers, absurd magnitudes,
  negative axes or uncertainty, an empty domain, a start or goal outside the domain and a
  horizon <= 0 are all errors.  Each raises :class:`ScenarioError` with a one-line message
  ``FILE: KEY: problem``, e.g. ``examples/bad.toml: obstacle[2].a: must be >= 0 (got -0.1)``;
  indices in ``KEY`` count from 0, in file order.
* Magnitudes: every number, whatever its unit (lengths, times, angles, ``omega``), is at
  most :data:`MAX_MAGNITUDE` (1e6) in absolute value, and a recorded trajectory changes by
  at most ``MAX_MAGNITUDE**2`` (1e12) per second between two samples, as fast as a
  sinusoid term can; beyond that the geometry would overflow.
* The file itself: UTF-8 (a leading byte-order mark is ignored), at most
  :data:`MAX_SCENARIO_BYTES` (64 MiB); arrays or inline tables nested a few hundred levels
  deep are refused as invalid TOML, since :mod:`tomllib` would exhaust Python's stack.
"""

from __future__ import annotations

import json
import os
import stat
import tomllib

import numpy as np

from .checks import MAX_MAGNITUDE
from .checks import show as _show
from .scenario_model import (  # the domain model, gathered here with its files
    MAX_OBSTACLES,
    Obstacle,
    Scenario,
    Sinusoid,
    Table,
    check_scenario,
    number_problem,
    paper_scenario,
    samples_problem,
    with_uncertainty,
)
from .uncertainty import UNCERTAINTY_MODELS, Bounded

__all__ = [
    "MAX_MAGNITUDE",
    "MAX_OBSTACLES",
    "MAX_SCENARIO_BYTES",
    "Obstacle",
    "Scenario",
    "ScenarioError",
    "Sinusoid",
    "Table",
    "check_scenario",
    "get_scenario",
    "load_scenario",
    "paper_scenario",
    "scenario_from_dict",
    "scenario_to_toml",
    "with_uncertainty",
]

MAX_SCENARIO_BYTES = 64 * 2**20  # [bytes] largest file load_scenario reads (64 MiB)
# MAX_MAGNITUDE (from checks, shared with the uncertainty models): the largest |value| of any
# number in a file and of an obstacle's semi-axes and uncertainty.


def get_scenario(spec="paper", *, h=None, k=None, theta_bound=None):
    """The paper's scenario or one from a file, optionally with every obstacle's uncertainty
    replaced (what the CLI's ``--scenario paper|FILE.toml --h --k --theta-bound-deg`` do).

    Parameters
    ----------
    spec : str or os.PathLike
        ``"paper"`` for :func:`paper_scenario` (with its default uncertainty), anything else
        is the path of a TOML scenario file (write ``./paper`` for a file named ``paper``).
    h, k : float, optional
        If given, the centre uncertainty [length] of every obstacle, >= 0.
    theta_bound : float, optional
        If given, the rotation uncertainty [rad] of every obstacle, >= 0.

    Returns
    -------
    Scenario
        With ``meta["overrides"]`` listing the values that were replaced, if any.

    Raises
    ------
    ScenarioError
        If the file is missing or malformed.
    ValueError
        If an override is negative, NaN, infinite or above :data:`MAX_MAGNITUDE` (the message
        names it).
    """
    sc = paper_scenario() if isinstance(spec, str) and spec == "paper" else load_scenario(spec)
    return with_uncertainty(sc, h=h, k=k, theta_bound=theta_bound)


# --- scenario files ----------------------------------------------------------------------


class ScenarioError(ValueError):
    """A missing, unreadable or malformed scenario; the message is one line.

    The message reads ``SOURCE: KEY: problem`` (or ``SOURCE: problem`` for a file-level
    error such as a TOML syntax error); ``source`` and ``key`` are also attributes.
    """

    def __init__(self, message, *, source=None, key=None):
        super().__init__(" ".join(str(message).splitlines()))
        self.source = source
        self.key = key


def load_scenario(path):
    """Read a scenario from a TOML file (schema in the module docstring).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Scenario
        With ``meta["source"]`` the path as given.

    Raises
    ------
    ScenarioError
        If the file is missing, unreadable, larger than :data:`MAX_SCENARIO_BYTES`, not
        UTF-8, not TOML (arrays or inline tables nested too deeply included) or not a valid
        scenario; the one-line message names the file and, where there is one, the
        offending key.

    Notes
    -----
    At most ``MAX_SCENARIO_BYTES + 1`` bytes are read, so a device or pipe that never ends
    is refused in bounded memory and time; a named pipe is read without blocking, and one
    that sends nothing for :data:`PIPE_TIMEOUT` [s] (no writer, or a stalled one) is refused.
    A UTF-8 byte-order mark at the start is ignored.
    """
    source = os.fsdecode(path)
    shown = _clip_source(source)
    try:
        mode = os.stat(path).st_mode
        if stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode):
            raw = _read_pipe(path, MAX_SCENARIO_BYTES + 1, shown, source)
        else:
            with open(path, "rb") as fh:
                # One byte past the limit tells a file that is too large (or an endless
                # stream such as /dev/zero) from one at the limit, without reading the rest.
                raw = fh.read(MAX_SCENARIO_BYTES + 1)
    except FileNotFoundError as err:
        raise ScenarioError(f"{shown}: no such file", source=source) from err
    except OSError as err:
        raise ScenarioError(f"{shown}: cannot read file ({err.strerror or err})",
                            source=source) from err
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{shown}: too large for a scenario file "
                            f"(over {MAX_SCENARIO_BYTES} bytes)", source=source)
    try:
        # Some editors start UTF-8 files with a byte-order mark, which TOML does not allow;
        # it is dropped after decoding, so byte offsets in decoding errors still count it.
        data = tomllib.loads(raw.decode("utf-8").removeprefix("\ufeff"))
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{shown}: not UTF-8 text ({err.reason} at byte {err.start})",
                            source=source) from err
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{shown}: invalid TOML: {err}", source=source) from err
    except RecursionError as err:
        # tomllib parses nested arrays and inline tables recursively, with no depth limit
        # of its own, so a few hundred levels exhaust Python's stack.
        raise ScenarioError(f"{shown}: invalid TOML: arrays or inline tables nested too "
                            f"deeply", source=source) from err
    return scenario_from_dict(data, source=source)


#: [s] How long a named pipe given as a scenario file may take to deliver its data.
PIPE_TIMEOUT = 10.0
#: Characters of a file's name shown in a message: a longer one is cut in the middle.
SHOWN_SOURCE = 120


def _clip_source(source):
    """``source`` for a one-line message: cut in the middle past :data:`SHOWN_SOURCE`."""
    if len(source) <= SHOWN_SOURCE:
        return source
    half = (SHOWN_SOURCE - 5) // 2
    return f"{source[:half]}[...]{source[-half:]}"


def _read_pipe(path, limit, shown, source):
    """Up to ``limit`` bytes of a named pipe (or socket), without blocking on one that has
    no writer (it reads as empty) and giving up when no data comes for
    :data:`PIPE_TIMEOUT`."""
    import select

    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    chunks, size = [], 0
    try:
        while size < limit:
            ready, _, _ = select.select([fd], [], [], PIPE_TIMEOUT)
            if not ready:
                raise ScenarioError(f"{shown}: a pipe that sent no data for "
                                    f"{PIPE_TIMEOUT:g} s", source=source)
            try:
                chunk = os.read(fd, min(1 << 16, limit - size))
            except BlockingIOError:
                continue
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    finally:
        os.close(fd)
    return b"".join(chunks)


def scenario_from_dict(data, source="<dict>"):
    """Build a scenario from the parsed contents of a scenario file.

    Parameters
    ----------
    data : dict
        What ``tomllib.load`` returns for a scenario file (schema in the module docstring);
        sequences may be lists or tuples.
    source : str
        Names the origin in error messages and in ``meta["source"]``.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        On the first problem found, with a one-line message ``SOURCE: KEY: problem``.
    """
    return _Reader(source).scenario(data)


_TOP_REQUIRED = ("domain", "start", "goal", "horizon")
_TOP_OPTIONAL = ("name", "description", "uncertainty", "obstacle")
_DOMAIN = ("xmin", "xmax", "ymin", "ymax")
_UNCERTAINTY = ("h", "k", "theta_bound_deg")
_OBSTACLE_REQUIRED = ("name", "a", "b")
_OBSTACLE_OPTIONAL = _UNCERTAINTY + ("x", "y", "theta", "samples", "uncertainty")
_COORDS = ("x", "y", "theta")


def _join(parent, child):
    return f"{parent}.{child}" if parent else str(child)


class _Reader:
    """Validates parsed scenario data, raising ScenarioError with the key path."""

    def __init__(self, source):
        self.source = str(source)

    def fail(self, key, problem):
        shown = _clip_source(self.source)
        where = f"{shown}: {key}" if key else shown
        raise ScenarioError(f"{where}: {problem}", source=self.source, key=key or None)

    # -- generic checks

    def table(self, key, value, required=(), optional=()):
        if not isinstance(value, dict):
            self.fail(key or "top level", f"must be a table (got {_show(value)})")
        allowed = set(required) | set(optional)
        for name in value:
            if name not in allowed:
                self.fail(_join(key, name),
                          f"unknown key (allowed: {', '.join(sorted(allowed))})")
        for name in required:
            if name not in value:
                self.fail(_join(key, name), "missing required key")
        return value

    def number(self, key, value):
        out, problem = number_problem(value)
        if problem:
            self.fail(key, problem)
        return out

    def nonneg(self, key, value):
        out = self.number(key, value)
        if out < 0:
            self.fail(key, f"must be >= 0 (got {_show(value)})")
        return out

    def array(self, key, value):
        if not isinstance(value, list | tuple):
            self.fail(key, f"must be an array (got {_show(value)})")
        return value

    def numbers(self, key, value):
        return [self.number(f"{key}[{i}]", v) for i, v in enumerate(self.array(key, value))]

    def string(self, key, value):
        if not isinstance(value, str) or not value.strip():
            self.fail(key, f"must be a non-empty string (got {_show(value)})")
        return value

    # -- the schema

    def scenario(self, data):
        self.table("", data, _TOP_REQUIRED, _TOP_OPTIONAL)
        meta = {"source": self.source}
        for name in ("name", "description"):
            if name in data:
                meta[name] = self.string(name, data[name])
        domain = self.domain(data["domain"])
        start = self.point("start", data["start"], domain)
        goal = self.point("goal", data["goal"], domain)
        horizon = self.number("horizon", data["horizon"])
        if horizon <= 0:
            self.fail("horizon", f"must be > 0 (got {_show(data['horizon'])})")
        defaults = ("bounded", {})
        if "uncertainty" in data:
            defaults = self.uncertainty_table("uncertainty", data["uncertainty"])
        entries = data.get("obstacle", [])
        if not isinstance(entries, list | tuple):
            self.fail("obstacle", f"must be an array of tables, [[obstacle]] "
                                  f"(got {_show(entries)})")
        if len(entries) > MAX_OBSTACLES:  # counted before any is built
            self.fail("obstacle", f"at most {MAX_OBSTACLES} obstacles (got {len(entries)}; "
                                  f"scenario.MAX_OBSTACLES)")
        obstacles, first_use = [], {}
        for i, entry in enumerate(entries):
            obstacle = self.obstacle(f"obstacle[{i}]", entry, defaults)
            if obstacle.name in first_use:
                self.fail(f"obstacle[{i}].name", f"duplicate name {obstacle.name!r} "
                                                 f"(first used by {first_use[obstacle.name]})")
            first_use[obstacle.name] = f"obstacle[{i}]"
            obstacles.append(obstacle)
        return Scenario(obstacles=tuple(obstacles), domain=domain, start=start, goal=goal,
                        horizon=horizon, meta=meta)

    def domain(self, value):
        self.table("domain", value, _DOMAIN)
        lo_x, hi_x, lo_y, hi_y = (self.number(f"domain.{n}", value[n]) for n in _DOMAIN)
        for axis, lo, hi in (("x", lo_x, hi_x), ("y", lo_y, hi_y)):
            if not lo < hi:
                self.fail(f"domain.{axis}max", f"must be > domain.{axis}min "
                                               f"(got {axis}min = {lo!r}, {axis}max = {hi!r})")
        return (lo_x, hi_x, lo_y, hi_y)

    def point(self, key, value, domain):
        coords = self.numbers(key, value)
        if len(coords) != 2:
            self.fail(key, f"must be [x, y], two numbers (got {len(coords)})")
        x, y = coords
        xmin, xmax, ymin, ymax = domain
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            self.fail(key, f"({x!r}, {y!r}) is outside the domain "
                           f"[{xmin!r}, {xmax!r}] x [{ymin!r}, {ymax!r}]")
        return (x, y)

    def obstacle(self, key, value, defaults):
        self.table(key, value, _OBSTACLE_REQUIRED, _OBSTACLE_OPTIONAL)
        name = self.string(f"{key}.name", value["name"])
        a = self.nonneg(f"{key}.a", value["a"])
        b = self.nonneg(f"{key}.b", value["b"])
        uncertainty = self.obstacle_uncertainty(key, value, defaults)
        given = [c for c in _COORDS if c in value]
        if given and "samples" in value:
            self.fail(key, "give either x, y, theta (sinusoids) or samples, not both")
        if "samples" in value:
            x, y, theta = self.samples(f"{key}.samples", value["samples"])
        elif given:
            for c in _COORDS:
                if c not in value:
                    self.fail(f"{key}.{c}", "missing required key (x, y and theta go together)")
            x, y, theta = (self.sinusoid(f"{key}.{c}", value[c], angle=c == "theta")
                           for c in _COORDS)
        else:
            self.fail(key, "missing trajectory: give x, y and theta, or samples")
        return Obstacle(name, a, b, x, y, theta, uncertainty=uncertainty)

    def uncertainty_table(self, key, value):
        """``(model name, {file key: number or list})`` of an uncertainty table, each number
        checked (``t_ref`` may be negative, every other number is >= 0)."""
        if not isinstance(value, dict):
            self.fail(key, f"must be a table (got {_show(value)})")
        model = value.get("model", "bounded")
        if not isinstance(model, str) or model not in UNCERTAINTY_MODELS:
            self.fail(_join(key, "model"), f"must be one of "
                                           f"{', '.join(map(repr, UNCERTAINTY_MODELS))} "
                                           f"(got {_show(model)})")
        cls = UNCERTAINTY_MODELS[model]
        keys = cls.file_keys()
        self.table(key, value, optional=("model",) + tuple(keys))
        out = {}
        for name, v in value.items():
            if name == "model":
                continue
            sub = _join(key, name)
            check = self.number if keys[name][1] == "time" else self.nonneg
            if name in cls.array_keys():
                out[name] = [check(f"{sub}[{i}]", x) for i, x in enumerate(self.array(sub, v))]
            else:
                out[name] = check(sub, v)
        return model, out

    def obstacle_uncertainty(self, key, value, defaults):
        """The obstacle's model: its ``[obstacle.uncertainty]`` table, or the scenario's
        ``[uncertainty]`` with the obstacle's own ``h``, ``k``, ``theta_bound_deg`` over it;
        keys the obstacle's table leaves out come from ``[uncertainty]`` when that is the same
        model (module docstring)."""
        legacy = [n for n in _UNCERTAINTY if n in value]
        if "uncertainty" in value:
            if legacy:
                self.fail(_join(key, legacy[0]), "give h, k and theta_bound_deg here or in "
                                                 "[obstacle.uncertainty], not both")
            where = _join(key, "uncertainty")
            model, table = self.uncertainty_table(where, value["uncertainty"])
            if model == defaults[0]:
                table = {**defaults[1], **table}
            missing_key = where
        else:
            model, table = defaults
            if legacy and model in ("table",):
                self.fail(_join(key, legacy[0]), f"the [uncertainty] default is a {model!r} "
                                                 f"model: give this obstacle its own "
                                                 f"[obstacle.uncertainty] table")
            table = {**table, **{n: self.nonneg(_join(key, n), value[n]) for n in legacy}}
            missing_key = key
        cls = UNCERTAINTY_MODELS[model]
        for name in cls.file_keys():
            if name not in table and name not in cls.optional_keys:
                self.fail(_join(missing_key, name),
                          "missing (give it here or in [uncertainty]; 0 for none)")
        try:
            return cls.from_dict(table)
        except (TypeError, ValueError) as err:
            self.fail(_join(key, "uncertainty"), str(err))

    def sinusoid(self, key, value, angle):
        if not isinstance(value, dict):
            return Sinusoid(self.number(key, value))
        offsets = ("c0", "c0_deg") if angle else ("c0",)
        self.table(key, value, optional=offsets + ("terms",))
        present = [o for o in offsets if o in value]
        if not present:
            self.fail(f"{key}.c0", "missing required key" + (" (or c0_deg [deg])" if angle else ""))
        if len(present) > 1:
            self.fail(key, "give c0 [rad] or c0_deg [deg], not both")
        c0 = self.number(f"{key}.{present[0]}", value[present[0]])
        if present[0] == "c0_deg":
            c0 = float(np.deg2rad(c0))
        terms = []
        for i, term in enumerate(self.array(f"{key}.terms", value.get("terms", []))):
            tkey = f"{key}.terms[{i}]"
            self.table(tkey, term, ("A", "omega"), ("phi",))
            terms.append((self.number(f"{tkey}.A", term["A"]),
                          self.number(f"{tkey}.omega", term["omega"]),
                          self.number(f"{tkey}.phi", term.get("phi", 0.0))))
        return Sinusoid(c0, tuple(terms))

    def samples(self, key, value):
        self.table(key, value, ("t", "x", "y"), ("theta", "theta_deg"))
        angles = [name for name in ("theta", "theta_deg") if name in value]
        if len(angles) != 1:
            self.fail(f"{key}.theta" if not angles else key,
                      "missing required key (theta [rad] or theta_deg [deg])" if not angles
                      else "give theta [rad] or theta_deg [deg], not both")
        t = self.numbers(f"{key}.t", value["t"])
        problem = samples_problem(np.array(t))
        if problem:
            self.fail(f"{key}.t", problem)
        columns = []
        for name in ("x", "y", angles[0]):
            column = self.numbers(f"{key}.{name}", value[name])
            if len(column) != len(t):
                self.fail(f"{key}.{name}", f"must have {len(t)} entries, as many as "
                                           f"{key}.t (got {len(column)})")
            self.slopes(f"{key}.{name}", t, column)
            if name == "theta_deg":
                column = np.deg2rad(column).tolist()
            columns.append(Table(tuple(t), tuple(column)))
        return tuple(columns)

    def slopes(self, key, t, column):
        # Samples a hair apart would make Table.speed_bound overflow; a sinusoid term within
        # the magnitude bound moves at most MAX_MAGNITUDE**2 per second, so a table may too.
        limit = MAX_MAGNITUDE**2
        with np.errstate(over="ignore"):
            slope = np.abs(np.diff(column)) / np.diff(t)
        steep = np.flatnonzero(slope > limit)
        if steep.size:
            i = int(steep[0])
            self.fail(key, f"changes faster than {limit:g} per second between "
                           f"t[{i}] = {t[i]!r} and t[{i + 1}] = {t[i + 1]!r}")


# --- writing scenario files ----------------------------------------------------------------


def _toml_number(value):
    # repr gives the shortest text that reads back to the same float, in a form TOML accepts.
    return repr(float(value))


def _toml_string(text):
    # JSON's escapes are TOML's, except that TOML also wants DEL escaped.
    return json.dumps(str(text), ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_array(values):
    return "[" + ", ".join(_toml_number(v) for v in values) + "]"


def _toml_sinusoid(s):
    terms = ", ".join(f"{{ A = {_toml_number(a)}, omega = {_toml_number(w)}, "
                      f"phi = {_toml_number(p)} }}" for a, w, p in s.terms)
    return f"{{ c0 = {_toml_number(s.c0)}, terms = [{terms}] }}"


def _toml_uncertainty(model):
    """The lines of an uncertainty table: a bounded model as today's three keys (no
    ``model``), any other with ``model`` first (:meth:`Uncertainty.to_dict`)."""
    table = model.to_dict()
    if isinstance(model, Bounded):
        del table["model"]
    def text(v):
        if isinstance(v, str):
            return _toml_string(v)
        return _toml_array(v) if isinstance(v, list) else _toml_number(v)
    return [f"{key} = {text(v)}" for key, v in table.items()]


def scenario_to_toml(scenario, *, comment=None):
    """The scenario as the text of a scenario file that :func:`load_scenario` reads back to an
    equal :class:`Scenario` (obstacle for obstacle, to the last bit).

    Numbers are written with ``repr``, the shortest text that reads back to the same float;
    angles in [rad] (``c0`` and ``theta``), except the uncertainty ``theta_bound_deg``, which
    the schema has only in degrees: it is written as a number of degrees that converts back
    to exactly the same radians when there is one (for ``np.deg2rad`` of any float number of
    degrees, such as the default 10 degrees), else the nearest.  A common uncertainty goes
    into ``[uncertainty]``, differing ones into each obstacle.  ``meta["name"]`` and
    ``meta["description"]`` are kept; ``comment`` (lines of text) goes at the top.

    Raises
    ------
    ValueError
        If an obstacle mixes sinusoids and tables, or its tables have different sample
        times: a file cannot say that.
    """
    lines = [f"# {line}".rstrip() for line in (comment or "").splitlines()]
    lines.append("# Schema: see the docstring of ellipse_planner.scenario.")
    for key in ("name", "description"):
        if key in scenario.meta:
            lines.append(f"{key} = {_toml_string(scenario.meta[key])}")
    lines += [f"horizon = {_toml_number(scenario.horizon)}  # [s]",
              f"start = {_toml_array(scenario.start)}",
              f"goal = {_toml_array(scenario.goal)}", "", "[domain]"]
    lines += [f"{key} = {_toml_number(v)}" for key, v in zip(_DOMAIN, scenario.domain,
                                                              strict=True)]
    models = {o.uncertainty for o in scenario.obstacles}
    shared = len(models) == 1
    if shared:
        lines += ["", "[uncertainty]"] + _toml_uncertainty(models.pop())
    for i, o in enumerate(scenario.obstacles):
        lines += ["", "[[obstacle]]", f"name = {_toml_string(o.name)}",
                  f"a = {_toml_number(o.a)}", f"b = {_toml_number(o.b)}"]
        own = not shared and isinstance(o.uncertainty, Bounded)
        if own:  # today's keys, in the obstacle itself
            lines += _toml_uncertainty(o.uncertainty)
        coords = (o.x, o.y, o.theta)
        if all(isinstance(c, Sinusoid) for c in coords):
            lines += [f"{name} = {_toml_sinusoid(c)}" for name, c in zip(_COORDS, coords,
                                                                          strict=True)]
        elif all(isinstance(c, Table) for c in coords) and o.x.t == o.y.t == o.theta.t:
            lines += ["[obstacle.samples]", f"t = {_toml_array(o.x.t)}"]
            lines += [f"{name} = {_toml_array(c.values)}" for name, c in zip(_COORDS, coords,
                                                                              strict=True)]
        else:
            raise ValueError(f"obstacle[{i}] ({o.name!r}): a scenario file takes x, y and "
                             f"theta as three sinusoids or as tables on the same sample "
                             f"times, not a mix")
        if not shared and not own:  # a model of its own, in a sub-table after the samples
            lines += ["[obstacle.uncertainty]"] + _toml_uncertainty(o.uncertainty)
    return "\n".join(lines) + "\n"
