"""A run owns its processes and stops cleanly (issue 37): a real run on the short tasks, started in
a subprocess and stopped by SIGTERM, by SIGKILL of its process or by Ctrl-C, leaves no process
behind; Ctrl-C ends within 2 s with one line; an unreachable Dask scheduler is one line; on a
cluster the jobs' logs and progress lines come back to the client."""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor, wait
from pathlib import Path

import pytest

from legmodel.model.spec import RunSpec
from legmodel.runtime import EXIT_STATUS, process_pool
from legmodel.search import Job, JobContext, search_map

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data" / "v0.9.3"
MARK = "LEGMODEL_TEST_RUN"
linux = pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="finds processes through /proc")
pytestmark = pytest.mark.serial  # its deadlines (Ctrl-C within 2 s) hold on a machine it does not share


def _marked(mark: str) -> list[int]:
    """Every process whose environment carries ``mark`` (the run, its server, workers, trackers)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                if f"{MARK}={mark}".encode() in Path(f"/proc/{d}/environ").read_bytes():
                    out.append(int(d))
            except OSError:
                pass
    return out


def _live(pids: list[int]) -> list[int]:
    """Those of ``pids`` not ended (a zombie has ended)."""
    alive = []
    for pid in pids:
        try:
            if Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
                alive.append(pid)
        except (OSError, IndexError):
            pass
    return alive


class Run:
    """``reproduce`` on the short tasks, 10 segments, 2 jobs, in its own session and folder."""

    def __init__(self, out: Path, *extra: str) -> None:
        self.mark = uuid.uuid4().hex
        env = dict(os.environ, PYTHONPATH=str(ROOT), **{MARK: self.mark})
        self.stdout, self.stderr = out.parent / f"{out.name}.out", out.parent / f"{out.name}.err"
        with open(self.stdout, "w") as o, open(self.stderr, "w") as e:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "legmodel", "reproduce", "--tasks", "short", "--segments", "10", "--jobs", "2",
                 "--out", str(out), *extra], env=env, cwd=ROOT, stdout=o, stderr=e, start_new_session=True)

    def processes(self) -> list[int]:
        return _live(_marked(self.mark))

    def wait_for(self, processes: int = 5, timeout: float = 90.0) -> None:
        """Until the run has ``processes`` (5: the run, its tracker, its server and two workers,
        then a second for the workers to be at their jobs; 3: the server just started, then a
        moment for it to be at its imports)."""
        t0 = time.perf_counter()
        while len(self.processes()) < processes:
            assert self.proc.poll() is None, self.output()
            assert time.perf_counter() - t0 < timeout, f"not {processes} processes after {timeout} s"
            time.sleep(0.02)
        time.sleep(1.0 if processes == 5 else 0.4)

    def gone_within(self, seconds: float) -> float:
        """Seconds until every process of the run has ended (fails after ``seconds``)."""
        t0 = time.perf_counter()
        while (left := self.processes()) or self.proc.poll() is None:
            if time.perf_counter() - t0 > seconds:
                for pid in left:
                    os.kill(pid, signal.SIGKILL)
                pytest.fail(f"processes {left} of the run still there {seconds} s after it was stopped")
            time.sleep(0.05)
        return time.perf_counter() - t0

    def output(self) -> str:
        return self.stdout.read_text() + self.stderr.read_text()

    def kill(self) -> None:
        for pid in self.processes():
            os.kill(pid, signal.SIGKILL)


@pytest.fixture
def run(tmp_path):
    runs: list[Run] = []

    def start(*extra: str) -> Run:
        runs.append(Run(tmp_path / f"run{len(runs)}", *extra))
        return runs[-1]

    yield start
    for r in runs:  # a failed test leaves nothing either
        r.kill()


@linux
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_a_stopped_run_leaves_no_process(run, sig):
    r = run("--configs", "0,2,4")
    r.wait_for()
    r.proc.send_signal(sig)
    seconds = r.gone_within(5.0)
    print(f"{sig.name}: every process gone {seconds:.2f} s after the signal")
    if sig == signal.SIGTERM:
        assert r.proc.returncode == EXIT_STATUS[signal.SIGTERM]
        assert r.stderr.read_text().splitlines() == [r.stderr.read_text().strip()]
        assert r.stderr.read_text().startswith("terminated: ")
    else:
        assert r.proc.returncode == -signal.SIGKILL


@linux
@pytest.mark.parametrize("processes", [5, 3], ids=["workers-solving", "server-starting"])
def test_ctrl_c_ends_the_run_within_2_s_with_one_line_of_what_it_kept(run, tmp_path, processes):
    (tmp_path / "run0").mkdir()
    shutil.copy(DATA / "config-2.nc", tmp_path / "run0" / "config-2.nc")  # an earlier result, kept
    before = (tmp_path / "run0" / "config-2.nc").read_bytes()
    r = run("--configs", "0,4")
    r.wait_for(processes)  # a server at its imports ignores Ctrl-C too
    t0 = time.perf_counter()
    os.killpg(r.proc.pid, signal.SIGINT)  # what the terminal does: the whole process group
    r.proc.wait(timeout=10)
    seconds = time.perf_counter() - t0
    r.gone_within(3.0)
    print(f"Ctrl-C: exit {seconds:.2f} s after the signal")
    assert r.proc.returncode == 130 and seconds <= 2.0
    lines = r.stderr.read_text().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("interrupted: kept config-2.nc in ") and "nothing partial written" in lines[0]
    assert "Traceback" not in r.output() and "KeyboardInterrupt" not in r.output() and "CasADi" not in r.output()
    assert (tmp_path / "run0" / "config-2.nc").read_bytes() == before
    assert not list((tmp_path / "run0").glob(".*.tmp"))


def test_an_unreachable_scheduler_is_one_line_within_10_s(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "legmodel", "reproduce", "--tasks", "short", "--segments", "10",
                           "--configs", "0", "--out", str(tmp_path), "--scheduler", "tcp://127.0.0.1:1"],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=60)
    seconds = time.perf_counter() - t0
    assert done.returncode == 2 and seconds < 10.0, (seconds, done.stderr)
    assert done.stderr.splitlines() == ["error: no Dask scheduler at tcp://127.0.0.1:1: Timed out trying to connect "
                                        "to tcp://127.0.0.1:1 after 4 s"]
    assert not list(tmp_path.glob("config-*.nc"))  # refused before any solve


def _worker_pid(_: int) -> int:
    time.sleep(0.2)
    return os.getpid()


def _crash(pids: set[int]) -> None:
    """A run that fails while its pool's workers are at 60-s jobs."""
    with process_pool(2) as pool:
        pids.update(pool.submit(_worker_pid, i).result() for i in range(4))
        wait([pool.submit(time.sleep, 60) for _ in range(2)], timeout=0.5)
        raise RuntimeError("a crash")


def test_a_pool_left_by_an_exception_kills_its_workers_at_once():
    pids: set[int] = set()
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="a crash"):
        _crash(pids)
    assert time.perf_counter() - t0 < 10.0  # not the 60 s of the jobs
    deadline = time.perf_counter() + 5.0
    while [p for p in pids if _live([p])] and time.perf_counter() < deadline:
        time.sleep(0.05)
    assert not [p for p in pids if _live([p])]


def test_a_pool_outlives_the_threads_that_submitted_to_it():
    """The book's steps submit from threads of their own that end before the pool: the server is
    linked to the main thread, not to whichever thread first submitted."""
    with process_pool(2) as pool, ThreadPoolExecutor(2) as threads:
        first = set(threads.map(lambda i: pool.submit(_worker_pid, i).result(), range(4)))
        threads.shutdown(wait=True)
        time.sleep(0.5)
        assert {pool.submit(_worker_pid, i).result() for i in range(4)} == first


@dataclasses.dataclass(frozen=True, eq=False)
class _Logging(Job):
    """A job that writes an IPOPT-like log and says a line, as the search's jobs do."""

    n: int = 0


def _logging_job(job: _Logging) -> tuple[int, str | None]:
    log = job.context.log(f"stage-{job.n}")
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(f"log of job {job.n}\n")
    say = job.context.say()
    if say is not None:
        say(f"stage {job.n} done")
    return job.n, job.context.log_dir


def test_on_a_cluster_the_jobs_logs_and_lines_come_back_to_the_client(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    logs = tmp_path / "logs"
    jobs = [_Logging(JobContext(RunSpec(0, "short"), str(logs), verbose=True), n) for n in range(3)]
    seen = []
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c) as client:
        results = search_map(_logging_job, jobs, client, seen.append)
    assert [n for n, _ in results] == [0, 1, 2] and sorted(n for n, _ in seen) == [0, 1, 2]
    assert all(where != str(logs) for _, where in results)  # the worker wrote into a folder of its own
    assert sorted(p.name for p in logs.iterdir()) == [f"config-0-stage-{n}.log" for n in range(3)]
    assert (logs / "config-0-stage-1.log").read_text() == "log of job 1\n"
    printed = capsys.readouterr().out.splitlines()
    assert sorted(printed) == [f"config 0: stage {n} done" for n in range(3)]
    here = search_map(_logging_job, jobs, None)  # in this process: the same jobs write where they say
    assert [where for _, where in here] == [str(logs)] * 3


@pytest.mark.slow
def test_a_run_on_a_dask_cluster_keeps_the_logs_and_lines_of_a_local_one(tmp_path):
    distributed = pytest.importorskip("distributed")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    argv = [sys.executable, "-m", "legmodel", "reproduce", "--tasks", "short", "--segments", "10", "--configs", "0"]
    local = subprocess.run([*argv, "--out", str(tmp_path / "local"), "--jobs", "2"], env=env, cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        dask = subprocess.run([*argv, "--out", str(tmp_path / "dask"), "--scheduler", c.scheduler_address], env=env,
                              cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert local.returncode == dask.returncode == 0, dask.stderr
    names = {w: sorted(p.name for p in (tmp_path / w / "logs").iterdir()) for w in ("local", "dask")}
    assert names["dask"] == names["local"] and len(names["dask"]) > 1  # not only the rigid stage's
    assert all("EXIT:" in (tmp_path / "dask" / "logs" / n).read_text() for n in names["dask"])  # whole logs
    stage_lines = {w: sorted(line for line in out.stdout.splitlines() if line.startswith("config 0: ["))
                   for w, out in (("local", local), ("dask", dask))}
    assert stage_lines["dask"] and len(stage_lines["dask"]) == len(stage_lines["local"])
