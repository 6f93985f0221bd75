"""A sweep's file is never silently wrong (issue 21, items 5-11): bad rows are refused with
their line, or dropped and redone when asked; one writer per file; a file that is refused is
left as it was; a killed sweep leaves no worker behind; a bad scheduler is one line.

Every plan uses a tiny GA (population 10, 5 generations) on the gallery's crossing, where it
certifies at once: tens of ms each."""

import csv
import fcntl
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from ellipse_planner import cli, sweep
from ellipse_planner.sweep import INPUT_COLUMNS, make_tasks, read_rows, run_sweep

TINY = {"population_size": [10], "max_generations": [5]}
SCENE = "gallery:crossing"  # on the paper's scene half the tiny plans need ~1 s of repair
TASKS = make_tasks([SCENE], range(4), options=TINY)
KEYS = [*INPUT_COLUMNS, "max_generations", "population_size"]


def _plans(out):
    """Each row's key, in file order."""
    return [tuple(r[c] for c in KEYS) for r in read_rows(out)]


def _good_file(tmp_path):
    out = tmp_path / "sweep.csv"
    assert run_sweep(TASKS, out).written == 4
    return out


def _lines(out):
    return out.read_bytes().split(b"\r\n")


def _with_line(out, index, line):
    """The file with its row ``index`` (0 the header) replaced by ``line`` (bytes)."""
    lines = _lines(out)
    lines[index] = line
    out.write_bytes(b"\r\n".join(lines))
    return out.read_bytes()


def _corrupt(kind, out):
    lines = _lines(out)
    cells = next(csv.reader([lines[3].decode()]))
    if kind == "keys only":  # a row with only its 9 key columns
        return _with_line(out, 3, ",".join(cells[:9]).encode())
    if kind == "not a number":  # 12 columns, one NOT_A_NUMBER
        return _with_line(out, 3, ",".join(cells[:11] + ["NOT_A_NUMBER"]).encode())
    if kind == "merged":  # a partial row merged with the next one
        merged = ",".join(cells[:10]) + lines[4].decode()
        del lines[4]
        lines[3] = merged.encode()
        out.write_bytes(b"\r\n".join(lines))
        return out.read_bytes()
    if kind == "bad cell":  # every column there, one unreadable
        cells[next(csv.reader([lines[0].decode()])).index("fun")] = "NOT_A_NUMBER"
        return _with_line(out, 3, _csv_line(cells))
    if kind == "duplicate":
        lines.insert(4, lines[3])
        out.write_bytes(b"\r\n".join(lines))
        return out.read_bytes()
    raise AssertionError(kind)


def _csv_line(cells):
    import io

    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow(cells)
    return buf.getvalue().encode()


KINDS = ["keys only", "not a number", "merged", "bad cell", "duplicate"]


@pytest.mark.parametrize("kind", KINDS)
def test_a_bad_row_is_refused_with_its_line_and_the_file_unchanged(tmp_path, kind):
    # Before: each of these resumed with "4 already there" and exit 0; the duplicate was kept.
    out = _good_file(tmp_path)
    before = _corrupt(kind, out)
    with pytest.raises(ValueError, match=r"sweep\.csv:\d+: bad row") as err:
        run_sweep(TASKS, out)
    assert ":4: bad row" in str(err.value) or ":5: bad row" in str(err.value)
    assert "--redo-bad" in str(err.value)
    assert out.read_bytes() == before


@pytest.mark.parametrize("kind", KINDS)
def test_redo_bad_drops_the_bad_rows_and_runs_their_plans_once(tmp_path, kind):
    out = _good_file(tmp_path)
    good = [p for p in _plans(out)]
    _corrupt(kind, out)
    result = run_sweep(TASKS, out, redo_bad=True)
    plans = _plans(out)
    assert sorted(plans) == sorted(good) and len(set(plans)) == 4  # every plan exactly once
    assert result.skipped + result.written == 4
    assert run_sweep(TASKS, out).written == 0  # and the file is good again


def test_cli_reports_a_bad_row_in_one_line_with_exit_2(tmp_path, capsys):
    out = _good_file(tmp_path)
    before = _corrupt("not a number", out)
    argv = ["sweep", "--scenario", SCENE, "--out", str(out), "--seeds", "0-3",
            "--population-size", "10", "--max-generations", "5", "--workers", "1"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sweep.csv:4: bad row" in err[0]
    assert out.read_bytes() == before
    assert cli.main(argv + ["--redo-bad"]) == 0
    assert len(set(_plans(out))) == 4 == len(_plans(out))
    assert "1 row written, 3 already there: 4 plans" in capsys.readouterr().err


# --- one writer per file ---------------------------------------------------------------------


def test_a_second_writer_is_refused_and_changes_nothing(tmp_path):
    out = _good_file(tmp_path)
    before = out.read_bytes()
    with open(out, "rb") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running sweep holds it
        with pytest.raises(ValueError, match="another sweep is writing to it"):
            run_sweep(make_tasks([SCENE], range(8), options=TINY), out)
    assert out.read_bytes() == before
    assert run_sweep(make_tasks([SCENE], range(8), options=TINY), out).written == 4


def test_two_sweeps_started_at_once_write_every_plan_exactly_once(tmp_path):
    # Before: both said "8 rows written"; the file held a fragment and a duplicate.
    out = tmp_path / "both.csv"
    argv = [sys.executable, "-m", "ellipse_planner", "sweep", "--scenario", SCENE, "--out",
            str(out), "--seeds", "0-7", "--population-size", "10", "--max-generations", "5",
            "--workers", "1"]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes in ([0, 0], [0, 2]), outs
    for p, (_, err) in zip(procs, outs, strict=True):
        if p.returncode == 2:
            assert err.strip().count("\n") == 0 and "another sweep is writing" in err
    plans = _plans(out)
    assert len(plans) == 8 == len(set(plans))
    with open(out, newline="") as fh:
        assert all(len(r) == len(next(csv.reader([out.read_text().splitlines()[0]])))
                   for r in csv.reader(fh))


# --- a file that is refused is left as it was ------------------------------------------------


@pytest.mark.parametrize("text", [b"my notes\nline two\n", b"one line, no newline",
                                  b"my notes\n"])
def test_an_unrelated_file_is_refused_untouched(tmp_path, text):
    # Before: a two-line notes.txt lost its second line before the refusal; a one-line file
    # was emptied and used.
    out = tmp_path / "notes.txt"
    out.write_bytes(text)
    with pytest.raises(ValueError, match="another sweep's columns, or is not a sweep's file"):
        run_sweep(TASKS, out)
    assert out.read_bytes() == text


def test_a_header_cut_short_is_written_whole(tmp_path):
    out = _good_file(tmp_path)
    header = _lines(out)[0]
    out.write_bytes(header[:25])  # killed while writing the header
    assert run_sweep(TASKS, out).written == 4
    assert _lines(out)[0] == header


@pytest.mark.parametrize("target", ["/dev/zero", "/dev/full", "dir"])
def test_out_must_be_a_regular_file(tmp_path, target, capsys):
    # Before: MemoryError tracebacks on /dev/zero and /dev/full.
    target = str(tmp_path) if target == "dir" else target
    assert cli.main(["sweep", "--out", target, "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out must be a CSV file" in err[0]


def test_minus_zero_is_the_same_plan_as_zero(tmp_path):
    # Before: --h -0 and --h 0 made two rows for one plan.
    out = tmp_path / "z.csv"
    assert run_sweep(make_tasks([SCENE], [0], h=[-0.0], options=TINY), out).written == 1
    again = run_sweep(make_tasks([SCENE], [0], h=[0.0], options=TINY), out)
    assert (again.skipped, again.written) == (1, 0)
    assert [r["h"] for r in read_rows(out)] == ["0.0"]


def test_too_many_seeds_are_refused_before_they_are_built(tmp_path, capsys):
    # Before: --seeds 0-10000000 sat for 120 s at 3 GB; larger ranges were MemoryErrors.
    t = time.perf_counter()
    for seeds in ("0-10000000", f"0-{10**30}"):
        with pytest.raises(SystemExit) as exc:  # argparse's own error: one line, status 2
            cli.main(["sweep", "--out", str(tmp_path / "x.csv"), "--seeds", seeds])
        assert exc.value.code == 2
    assert not (tmp_path / "x.csv").exists()  # refused before the file is opened
    assert time.perf_counter() - t < 5
    err = capsys.readouterr().err
    assert err.count("at most 100000 seeds") == 2 and "Traceback" not in err
    with pytest.raises(ValueError, match="at most 100000"):
        make_tasks(["paper"] * 2, range(60_000))


# --- a killed sweep leaves no worker behind -----------------------------------------------


def _children(pid):
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_the_sweep_ends_its_pool_workers(tmp_path):
    # Before: the workers ran on for 25 minutes with parent PID 1.
    out = tmp_path / "k.csv"
    proc = subprocess.Popen([sys.executable, "-m", "ellipse_planner", "sweep", "--out",
                             str(out), "--seeds", "0-99", "--workers", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        workers = []
        while len(workers) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
            workers = _children(proc.pid)
        assert len(workers) >= 2
        time.sleep(1.0)  # the workers are planning
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers)
    finally:
        proc.kill()
        for w in _children(proc.pid):
            os.kill(w, signal.SIGKILL)


# --- a bad scheduler is one line --------------------------------------------------------------


def _server(reply):
    """A TCP server on localhost that sends ``reply`` to each connection (or nothing)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    held = []

    def serve():
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            held.append(conn)
            if reply:
                try:
                    conn.sendall(reply)
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    return srv, f"tcp://127.0.0.1:{srv.getsockname()[1]}"


@pytest.mark.parametrize("reply", [b"HTTP/1.1 200 OK\r\n\r\nnot dask" * 8, b""])
def test_a_server_that_is_not_a_scheduler_is_one_line(tmp_path, capsys, monkeypatch, reply):
    # Before: 40 lines ending in "Unable to allocate 3.07 EiB"; a silent server hung forever.
    pytest.importorskip("distributed")
    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT", 2.0)
    srv, address = _server(reply)
    try:
        t = time.perf_counter()
        assert cli.main(["sweep", "--out", str(tmp_path / "s.csv"), "--scheduler",
                         address]) == 2
        assert time.perf_counter() - t < 15
    finally:
        srv.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: --scheduler {address}")
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.parametrize("address, message", [
    ("tls://127.0.0.1:8786", "tls:// needs certificates"),
    ("inproc://x", "expected tcp://HOST:PORT"),
    ("tcp://nowhere", "expected tcp://HOST:PORT")])
def test_addresses_the_command_line_cannot_use_are_one_line(tmp_path, capsys, address,
                                                            message):
    pytest.importorskip("distributed")
    assert cli.main(["sweep", "--out", str(tmp_path / "s.csv"), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
