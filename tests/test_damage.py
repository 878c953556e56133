"""A results folder survives damage: a damaged result file is named, set aside and solved again; a
summary.json of any wrong shape is rebuilt; stray temporary files of killed runs are removed; files
follow the umask. Every repair says so in one line, and the good results beside it stay as they were.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from legmodel.cli import main
from legmodel.results import (
    DamagedResult,
    ResultsFolder,
    atomic,
    cached_json,
    read_result,
    remove_stale_temps,
    result_attrs,
    write_dataset,
    write_json,
)

#: The run of the fixture's folder (the reruns find it cached).
RUN = ["reproduce", "--tasks", "short", "--segments", "4", "--t-max", "9", "--starts", "1", "--jobs", "1"]
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def solved(tmp_path_factory) -> Path:
    """Configurations 0 and 2 solved once on the short tasks (4 segments, one start)."""
    out = tmp_path_factory.mktemp("damage-solved")
    assert main([*RUN, "--configs", "0,2", "--out", str(out)]) == 0
    return out


@pytest.fixture
def folder(solved, tmp_path) -> Path:
    """A copy of the solved folder, to damage."""
    out = tmp_path / "results"
    shutil.copytree(solved, out)
    return out


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def aside(folder: Path, name: str) -> list[Path]:
    return sorted(folder.glob(f"{name}.damaged-*"))


def overwrite(path: Path, offset: int, data: bytes) -> None:
    with open(path, "r+b") as f:
        f.seek(offset)
        f.write(data)


def rerun(configs: str, folder: Path, capsys) -> tuple[int, str]:
    """The CLI run into ``folder``; its exit code and everything it printed."""
    code = main([*RUN, "--configs", configs, "--out", str(folder)])
    out = capsys.readouterr()
    text = out.out + out.err
    assert "Traceback" not in text
    return code, text


def test_a_truncated_sibling_while_the_summary_is_rebuilt(folder, capsys):
    """Probe 2: the run of config 0 (cached) rebuilds summary.json past a truncated config-2.nc."""
    good = sha(folder / "config-0.nc")
    os.truncate(folder / "config-2.nc", (folder / "config-2.nc").stat().st_size // 3)
    (folder / "summary.json").unlink()
    code, text = rerun("0", folder, capsys)
    assert code == 0
    [moved] = aside(folder, "config-2.nc")
    assert f"damaged result config-2.nc (truncated): set aside as {moved.name}" in text
    assert text.count("damaged result") == 1
    assert not (folder / "config-2.nc").exists()
    assert set(json.loads((folder / "summary.json").read_text())) == {"0"}
    assert sha(folder / "config-0.nc") == good


def test_bytes_flipped_in_the_data_are_found_and_solved_again(folder, capsys):
    """Probe 3: bytes inside an array's storage (the motor torques) fail Fletcher32; the run solves it again."""
    good = sha(folder / "config-2.nc")
    with h5py.File(folder / "config-0.nc") as f:
        offset = f["u"].id.get_chunk_info(0).byte_offset
    overwrite(folder / "config-0.nc", offset + 8, b"\x7f" * 16)  # 1e304 and more, were it read
    with pytest.raises(DamagedResult, match="checksum of its arrays failed"):
        read_result(folder / "config-0.nc")
    code, text = rerun("0", folder, capsys)
    assert code == 0
    [moved] = aside(folder, "config-0.nc")
    assert "damaged result config-0.nc (Fletcher32 checksum of its arrays failed)" in text
    assert "config 0: converged" in text  # solved again, not served from the cache
    assert read_result(folder / "config-0.nc").attrs["converged"]
    assert sha(folder / "config-2.nc") == good


def test_values_changed_behind_fletcher32_fail_the_arrays_checksum(folder, capsys):
    """An array rewritten through HDF5 (its Fletcher32 then matches): the file's SHA-256 of its arrays does not."""
    with h5py.File(folder / "config-0.nc", "r+") as f:
        f["k"][0] = 1e304
    assert ResultsFolder(folder).checked(0) is None
    assert "checksum of its arrays failed" in capsys.readouterr().err
    assert aside(folder, "config-0.nc")


def test_a_changed_number_in_the_metadata_fails_its_checksum(folder, capsys):
    """A digit of the stored run specification changed in the file's bytes: valid JSON, another
    problem; the metadata checksum tells."""
    data = (folder / "config-2.nc").read_bytes()
    at = data.index(b'"T_max": 9.0')
    overwrite(folder / "config-2.nc", at, b'"T_max": 8.0')
    with pytest.raises(DamagedResult, match="checksum of its metadata failed"):
        result_attrs(folder / "config-2.nc")
    assert ResultsFolder(folder).checked(2) is None
    assert "damaged result config-2.nc (checksum of its metadata failed)" in capsys.readouterr().err


@pytest.mark.parametrize("seed", range(6))
def test_random_bytes_in_the_middle_are_never_served(folder, capsys, seed):
    """2,000 random bytes in the middle of a file (metadata or data): it is set aside, or what it
    serves is what was written (the bytes fell in unused space)."""
    path = folder / "config-0.nc"
    before = read_result(path)
    rng = np.random.default_rng(seed)
    size = path.stat().st_size
    overwrite(path, int(rng.integers(size // 4, 3 * size // 4 - 2000)), rng.bytes(2000))
    ds = ResultsFolder(folder).checked(0)
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Exception ignored" not in err
    if ds is None:
        assert "damaged result config-0.nc" in err and aside(folder, "config-0.nc")
    else:
        xr.testing.assert_identical(ds, before)


def test_a_file_without_a_field_is_set_aside(folder, capsys):
    """A file of before the checksums (none in it) that lacks a field the summary needs."""
    with h5py.File(folder / "config-2.nc", "r+") as f:
        for key in ("checksum_metadata", "checksum_arrays", "verification"):
            del f.attrs[key]
    assert ResultsFolder(folder).update_summary([0, 2]).keys() == {"0"}
    err = capsys.readouterr().err
    assert "damaged result config-2.nc (lacks verification)" in err
    assert aside(folder, "config-2.nc")


@pytest.mark.parametrize(("text", "said"), [
    ("[]", "is JSON but not an object"),
    ("{\"0\": {bad json", "is not JSON (JSONDecodeError)"),
    (b"\x00\xff garbage", "is not JSON (UnicodeDecodeError)"),
    ("{\"0\": 3, \"2\": {}}", "has an entry 0 that is not an object"),
    ("{\"0\": {\"objective\": 1.0}}", "has an entry 0 without configuration"),
])
def test_a_summary_of_any_wrong_shape_is_rebuilt(folder, capsys, text, said):
    good = {name: sha(folder / name) for name in ("config-0.nc", "config-2.nc")}
    expected = json.loads((folder / "summary.json").read_text())
    path = folder / "summary.json"
    path.write_bytes(text) if isinstance(text, bytes) else path.write_text(text)
    code, out = rerun("0", folder, capsys)
    assert code == 0
    assert f"{folder / 'summary.json'} {said}" in out and "rebuilt from the result files" in out
    assert out.count("rebuilt") == 1
    data = json.loads((folder / "summary.json").read_text())
    assert data.keys() == expected.keys() and data["2"]["objective"] == expected["2"]["objective"]
    assert {name: sha(folder / name) for name in good} == good


def test_a_summary_that_lags_the_files_is_rebuilt_with_a_line(folder, capsys):
    data = json.loads((folder / "summary.json").read_text())
    (folder / "summary.json").write_text(json.dumps({"0": data["0"]}))
    assert ResultsFolder(folder).summary().keys() == {"0", "2"}
    assert "summary.json lacks configuration 2: rebuilt" in capsys.readouterr().err


@pytest.mark.parametrize(("text", "said"), [("[]", "JSON but not an object"), ("{bad", "JSONDecodeError")])
def test_a_damaged_study_file_is_computed_again_with_a_line(tmp_path, capsys, text, said):
    (tmp_path / "study.json").write_text(text)
    assert cached_json(tmp_path / "study.json", "key") is None
    assert f"damaged study file {tmp_path / 'study.json'} ({said}): computed again" in capsys.readouterr().err
    assert cached_json(tmp_path / "missing.json", "key") is None
    assert capsys.readouterr().err == ""


WRITER = """
import sys, time
from pathlib import Path
from legmodel.results import atomic
atomic(Path(sys.argv[1]), lambda tmp: (print(tmp, flush=True), time.sleep(120)))
"""


def _writer(path: Path) -> tuple[subprocess.Popen, Path]:
    """A process stopped in the middle of an atomic write of ``path``, and its temporary file."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True, env=env)
    tmp = Path(proc.stdout.readline().strip())
    proc.stdout.close()
    return proc, tmp


def test_temporary_files_of_dead_writers_are_removed_and_live_ones_kept(folder, capsys):
    dead, dead_tmp = _writer(folder / "config-0.nc")
    dead.send_signal(signal.SIGKILL)  # kill -9 during a write
    dead.wait()
    live, live_tmp = _writer(folder / "summary.json")
    old = folder / ".config-2.nc.k3j4h5x_.tmp"  # one of before the writer's name (mkstemp's)
    young = folder / ".summary.json.a8d7f6e_.tmp"
    for p in (old, young):
        p.write_bytes(b"partial")
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    for p in (dead_tmp, live_tmp):  # older than a write takes, younger than STALE_AFTER_S
        os.utime(p, (time.time() - 120, time.time() - 120))
    good = {name: sha(folder / name) for name in ("config-0.nc", "config-2.nc")}
    try:
        code, text = rerun("0", folder, capsys)
        assert code == 0
        assert not dead_tmp.exists() and not old.exists()
        assert live_tmp.exists() and young.exists()  # their writers may be alive: a run never removes them
        assert f"{dead_tmp} (its writer, process {dead.pid}, has ended)" in text
        assert f"{old} (untouched for 60 min)" in text
        assert text.count("removed a temporary file") == 2
    finally:
        live.kill()
        live.wait()
    assert remove_stale_temps(folder) == [live_tmp]  # its writer has ended now
    host = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())  # as the writer names itself
    fresh = folder / f".config-0.nc.{host}_{live.pid}_0123abcd.tmp"
    fresh.write_bytes(b"partial")  # a dead pid's file younger than a minute: maybe another container's
    assert remove_stale_temps(folder) == [] and fresh.exists()
    assert {name: sha(folder / name) for name in good} == good


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_files_follow_the_umask(solved, tmp_path, umask, mode):
    ds = xr.load_dataset(solved / "config-0.nc", engine="h5netcdf")
    before = os.umask(umask)
    try:
        write_dataset(ds, tmp_path / "config-0.nc")
        write_json({"a": 1}, tmp_path / "summary.json")
        atomic(tmp_path / "other.txt", lambda tmp: Path(tmp).write_text("x"))
    finally:
        os.umask(before)
    for name in ("config-0.nc", "summary.json", "other.txt"):
        assert (tmp_path / name).stat().st_mode & 0o777 == mode, name
    assert not list(tmp_path.glob(".*.tmp"))


def test_the_checksums_change_no_number(solved, tmp_path):
    """A file written again (its checksums and Fletcher32 anew) reads back the same arrays and attributes."""
    ds = xr.load_dataset(solved / "config-2.nc", engine="h5netcdf")
    write_dataset(ds, tmp_path / "config-2.nc")
    xr.testing.assert_identical(read_result(tmp_path / "config-2.nc"), read_result(solved / "config-2.nc"))
    with h5py.File(tmp_path / "config-2.nc") as f:
        assert all(f[name].fletcher32 for name in ("q", "u", "k", "time", "T_task"))


def test_the_books_search_solves_a_damaged_result_again(folder, capsys):
    """``search_once`` (the book's step): its record says searched, but a damaged file is solved again."""
    from legmodel.results import spec_of
    from legmodel.search import Group, search_once

    specs = [spec_of(ResultsFolder(folder).read(c)) for c in (0, 2)]
    first = search_once(Group(specs, folder), progress=None)  # cached: records the search
    good = sha(folder / "config-2.nc")
    with h5py.File(folder / "config-0.nc") as f:
        offset = f["q"].id.get_chunk_info(0).byte_offset
    overwrite(folder / "config-0.nc", offset, b"\x00" * 64)
    again = search_once(Group(specs, folder), progress=None)
    assert "damaged result config-0.nc" in capsys.readouterr().err
    assert again["0"]["objective"] == pytest.approx(first["0"]["objective"], rel=1e-6)
    assert read_result(folder / "config-0.nc").attrs["converged"] and aside(folder, "config-0.nc")
    assert sha(folder / "config-2.nc") == good


def test_a_damaged_search_record_is_said_and_searched_again(folder, capsys):
    from legmodel.results import spec_of
    from legmodel.search import Group, search_once

    specs = [spec_of(ResultsFolder(folder).read(c)) for c in (0, 2)]
    (folder / "searched.json").write_text("[]")
    assert search_once(Group(specs, folder), progress=None).keys() == {"0", "2"}
    assert "searched.json (JSON but not an object)" in capsys.readouterr().err
    assert json.loads((folder / "searched.json").read_text())["key"]


LOCKER = """
import sys, time
import h5py
with h5py.File(sys.argv[1], "r+"):  # HDF5's lock, as a writer elsewhere holds it
    print("locked", flush=True)
    sys.stdin.read()  # until the test lets go
"""


def test_a_good_file_locked_by_another_process_is_not_set_aside(folder, capsys):
    """Locked is not damaged: the read fails as the system's error and the file stays in place."""
    path = folder / "config-2.nc"
    locker = subprocess.Popen([sys.executable, "-c", LOCKER, str(path)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert locker.stdout.readline().strip() == "locked"
        with pytest.raises(OSError, match="lock") as caught:
            ResultsFolder(folder).checked(2)
        assert not isinstance(caught.value, DamagedResult)
    finally:
        locker.communicate(timeout=30)  # closes its file
    assert "damaged" not in capsys.readouterr().err and not aside(folder, "config-2.nc")
    assert ResultsFolder(folder).checked(2) is not None  # in place, and good
