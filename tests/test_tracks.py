"""The vendored ETH/UCY tracks and their strict reader (issue 22, item 1)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import ellipse_planner
from ellipse_planner.tracks import DT, FRAME_RATE, SCENES, TrackError, Tracks, load_tracks

# The README's table: people, frames, most people in one frame.
TABLE = {
    "eth": (360, 876, 27),
    "hotel": (389, 1168, 18),
    "zara01": (148, 872, 20),
    "zara02": (204, 1052, 20),
    "students001": (415, 444, 75),
}
DATA = Path(str(resources.files("ellipse_planner") / "data" / "pedestrians"))


@pytest.fixture(scope="module")
def scenes():
    return {name: load_tracks(name) for name in SCENES}


def test_the_five_files_and_their_readme_ship_inside_the_package():
    assert set(SCENES) == set(TABLE)
    assert sorted(SCENES.values()) == sorted(p.name for p in DATA.glob("*.txt"))
    assert DATA.is_relative_to(Path(ellipse_planner.__file__).parent)
    readme = (DATA / "README.md").read_text(encoding="utf-8")
    for cited in ("Pellegrini et al., ICCV 2009", "Lerner et al., Eurographics 2007",
                  "Trajectron-plus-plus", "MIT licence", "0.4 s"):
        assert cited in readme


@pytest.mark.parametrize("name", list(TABLE))
def test_counts_match_the_readme_table(scenes, name):
    tracks = scenes[name]
    people, frames, most = TABLE[name]
    assert len(tracks) == len(tracks.people) == tracks.ids.size == people
    assert tracks.frames.size == tracks.counts.size == frames
    assert tracks.counts.max() == most
    assert tracks.counts.sum() == tracks.frame.size
    assert tracks.name == name and tracks.path == str(DATA / SCENES[name])


@pytest.mark.parametrize("name", list(TABLE))
def test_times_are_frame_over_25_and_each_person_moves_forward_in_time(scenes, name):
    tracks = scenes[name]
    raw = np.loadtxt(DATA / SCENES[name])
    np.testing.assert_array_equal(np.sort(tracks.times), np.sort(raw[:, 0] / 25.0))
    np.testing.assert_array_equal(tracks.frames, np.unique(raw[:, 0]) / 25.0)
    assert tracks.span == (raw[:, 0].min() / 25.0, raw[:, 0].max() / 25.0)
    for pid, times, xy in tracks:
        assert np.all(np.diff(times) > 0)
        assert xy.shape == (times.size, 2)
        rows = raw[raw[:, 1] == pid]
        np.testing.assert_array_equal(xy, rows[:, 2:])  # file order is time order
        np.testing.assert_array_equal(tracks[pid].times, rows[:, 0] / FRAME_RATE)
    assert np.isclose(DT, 0.4) and FRAME_RATE == 25.0


def test_present_interpolates_between_frames_and_only_within_a_track(scenes):
    tracks = scenes["zara01"]
    for t, count in zip(tracks.frames[::97], tracks.counts[::97], strict=True):
        ids, xy = tracks.present(t)
        assert ids.size == count  # at a frame: exactly the people annotated in it
        here = tracks.times == t
        order = np.argsort(tracks.id[here])
        np.testing.assert_array_equal(ids, tracks.id[here][order])
        np.testing.assert_array_equal(xy, tracks.xy[here][order])
    pid, times, xy = tracks.people[7]
    mid = 0.5 * (times[3] + times[4])
    ids, pos = tracks.present(mid)
    np.testing.assert_allclose(pos[ids == pid][0], 0.5 * (xy[3] + xy[4]), rtol=0, atol=1e-12)
    t_quarter = times[3] + 0.25 * DT
    ids, pos = tracks.present(t_quarter)
    np.testing.assert_allclose(pos[ids == pid][0], 0.75 * xy[3] + 0.25 * xy[4], atol=1e-12)
    assert pid not in tracks.present(times[0] - 0.2)[0]
    assert pid not in tracks.present(times[-1] + 0.2)[0]
    assert pid in tracks.present(times[-1])[0] and pid in tracks.present(times[0])[0]
    ids, xy = tracks.present(tracks.span[1] + 100.0)
    assert ids.size == 0 and xy.shape == (0, 2)
    with pytest.raises(ValueError, match="t must be one finite time"):
        tracks.present(np.nan)


@pytest.mark.parametrize("name", list(TABLE))
def test_windows_are_every_run_of_consecutive_frames(scenes, name):
    tracks = scenes[name]
    ids, t0, xy = tracks.windows(20)
    # these files have no gaps within a person's track: n frames give n - 19 windows
    expected = sum(max(0, p.times.size - 19) for p in tracks)
    assert ids.size == t0.size == xy.shape[0] == expected
    assert xy.shape[1:] == (20, 2)
    for i in range(0, ids.size, max(1, ids.size // 25)):
        times, pxy = tracks[ids[i]].times, tracks[ids[i]].xy
        j = int(np.flatnonzero(times == t0[i])[0])
        np.testing.assert_array_equal(xy[i], pxy[j:j + 20])


def test_windows_skip_a_gap_in_a_track():
    frames = np.array([0, 10, 20, 40, 50, 60, 70])  # frame 30 is missing
    tracks = Tracks("gap", "", frames, np.ones(7), np.zeros((7, 2)))
    ids, t0, _ = tracks.windows(3)
    np.testing.assert_array_equal(t0, [0.0, 40 / 25, 50 / 25])


def test_tracks_from_arrays_sort_and_refuse_a_person_twice_in_a_frame():
    tracks = Tracks("toy", "", [20, 10, 10], [1, 1, 2], [[2, 0], [1, 0], [5, 5]])
    np.testing.assert_array_equal(tracks[1].times, [0.4, 0.8])
    np.testing.assert_array_equal(tracks[1].xy, [[1, 0], [2, 0]])
    with pytest.raises(ValueError, match="person 1 appears twice in frame 10"):
        Tracks("toy", "", [10, 10], [1, 1], [[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="integers"):
        Tracks("toy", "", [10.5], [1], [[0, 0]])
    with pytest.raises(ValueError, match="finite"):
        Tracks("toy", "", [10], [1], [[np.nan, 0]])
    with pytest.raises(KeyError, match="no person with id 3"):
        tracks[3]


# --- bad files ---------------------------------------------------------------------------

GOOD = ["0\t1.0\t1.5\t2.5", "0\t2.0\t3.0\t4.0", "10\t1.0\t1.9\t2.6", "10\t2.0\t3.1\t4.2",
        "20\t1.0\t2.3\t2.7"]


def _write(tmp_path, lines, name="t.txt"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _error(path):
    with pytest.raises(TrackError) as info:
        load_tracks(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path))
    assert isinstance(info.value, ValueError)
    return info.value


def test_a_good_file_reads_with_blank_lines_crlf_spaces_and_a_bom(tmp_path):
    path = tmp_path / "ok.txt"
    text = "\ufeff" + "\r\n".join(GOOD[:2] + ["", "  "] + ["10 1 1.9 2.6", "10.0  2  3.1 4.2"])
    path.write_text(text + "\r\n", encoding="utf-8")
    tracks = load_tracks(path)
    assert tracks.name == tracks.path == str(path)
    np.testing.assert_array_equal(tracks[1].xy, [[1.5, 2.5], [1.9, 2.6]])
    np.testing.assert_array_equal(tracks[2].times, [0.0, 0.4])


@pytest.mark.parametrize(("line", "problem"), [
    ("10\t1.0\t1.9", "expected 4 fields 'frame id x y', got 3"),
    ("10\t1.0\t1.9\t2.6\t7", "expected 4 fields 'frame id x y', got 5"),
    ("10\t1.0\tnan\t2.6", "x must be a finite number (got 'nan')"),
    ("10\t1.0\t1.9\t-inf", "y must be a finite number (got '-inf')"),
    ("10\tabc\t1.9\t2.6", "id is not a decimal number (got 'abc')"),
    ("10\t1.0\t1_9\t2.6", "x is not a decimal number (got '1_9')"),
    ("10.5\t1.0\t1.9\t2.6", "frame must be an integer (got '10.5')"),
    ("10\t1.25\t1.9\t2.6", "id must be an integer (got '1.25')"),
    ("10\t1\t1e7\t2.6", "x must be at most 1e+06 in magnitude (got '1e7')"),
])
def test_a_bad_line_is_named_with_its_number(tmp_path, line, problem):
    lines = GOOD[:2] + [line] + GOOD[3:]
    err = _error(_write(tmp_path, lines))
    assert str(err).startswith(f"{tmp_path / 't.txt'}: line 3: {problem}")
    assert err.line == 3 and err.source == str(tmp_path / "t.txt")


def test_a_decreasing_frame_is_refused(tmp_path):
    err = _error(_write(tmp_path, GOOD[:3] + ["0\t3.0\t1.0\t1.0"] + GOOD[3:]))
    assert ": line 4: frame 0 after frame 10 on line 3: frames must not decrease" in str(err)
    # a person's own frames going back is the same error: frames are in file order
    err = _error(_write(tmp_path, GOOD + ["10\t1.0\t2.0\t2.0"]))
    assert "line 6: frame 10 after frame 20" in str(err)


def test_a_duplicate_id_within_a_frame_is_refused(tmp_path):
    err = _error(_write(tmp_path, GOOD[:4] + ["10\t1.0\t0.0\t0.0"] + GOOD[4:]))
    assert ": line 5: person 1 twice in frame 10 (first on line 3)" in str(err)
    assert err.line == 5


def test_the_first_problem_in_file_order_is_the_one_reported(tmp_path):
    lines = GOOD[:2] + ["10\t1.0\t1.0\t1.0", "5\t2.0\t1.0\t1.0", "20\tbad\t1\t1"]
    assert _error(_write(tmp_path, lines)).line == 4  # the decrease, before the bad field
    lines = GOOD[:2] + ["20\tbad\t1\t1", "5\t2.0\t1.0\t1.0", "0\t2.0\t3.0\t4.0"]
    err = _error(_write(tmp_path, lines))
    assert err.line == 3 and "id is not a decimal number" in str(err)


def test_unknown_names_missing_empty_and_undecodable_files(tmp_path):
    with pytest.raises(TrackError) as info:
        load_tracks("univ")
    assert str(info.value) == ("univ: no such file, and not a scene name (known: eth, hotel, "
                               "zara01, zara02, students001)")
    err = _error(_write(tmp_path, ["", "   "]))
    assert "no observations" in str(err)
    err = _error(tmp_path)  # a directory
    assert "cannot read file" in str(err)
    path = tmp_path / "latin1.txt"
    path.write_bytes(("\n".join(GOOD[:2]) + "\n0\t3\t1\t1 \xe9\n").encode("latin-1"))
    err = _error(path)
    assert err.line == 3 and "not UTF-8" in str(err)
    with pytest.raises(TrackError, match="a scene must be a name"):
        load_tracks(3.5)
