"""What a notebook user expects of a run: other Python threads keep running,
Ctrl-C stops it cleanly and a second call resumes it, progress is a tqdm
bar, the caller's callable or nothing, and nothing else is printed."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

import gaitsweep

CELLS = 9  # of sweeps/quick.toml


def replicates_for(quick: Path, seconds: float, threads: int) -> int:
    """Replicates of quick.toml that take about `seconds` on `threads`, from
    the plan's calibration (which times this build)."""
    per_job = float(gaitsweep.plan(quick, threads=threads)["seconds_per_job"])
    return max(4, math.ceil(seconds * threads / (per_job * CELLS)))


def test_other_python_threads_run_while_jobs_run(tmp_path: Path, quick: Path) -> None:
    replicates = replicates_for(quick, 3.0, threads=1)
    ticks = 0
    done = threading.Event()

    def tick() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    # The ticker's count at each report, from the run's start (every job
    # to run found) to its end (every job done): the engine's time only.
    seen: list[int] = []
    ticker = threading.Thread(target=tick)
    ticker.start()
    try:
        gaitsweep.run(
            quick,
            out=tmp_path / "o",
            threads=1,
            set={"replicates": replicates},
            progress=lambda done, total: seen.append(ticks),
        )
    finally:
        done.set()
        ticker.join()
    during = seen[-1] - seen[0]
    # A liveness bound: near 1000 ticks a second are expected over the
    # seconds the jobs take (from the plan's calibration). An interpreter
    # held by the run gives the ticker a turn at a report at most (one
    # each 0.1 s).
    assert during >= 300, f"{during} ticks over {len(seen)} reports"


# Runs a sweep, is interrupted, and runs it again; prints a JSON line once
# two jobs are done, and one at the end of each call.
CHILD = textwrap.dedent(
    """
    import json, sys
    import gaitsweep

    spec, out, replicates = sys.argv[1], sys.argv[2], int(sys.argv[3])
    seen, announce = [], [True]

    # The signal is sent as soon as the line is read, so it may interrupt
    # this very call (the run then stops and goes on reporting the jobs in
    # flight): the counts are kept and the line marked printed first, so
    # that the next line is the interrupted run's, whatever the moment.
    def progress(done, total):
        seen.append([done, total])
        if announce[0] and done >= 2:
            announce[0] = False
            print(json.dumps({"running": [done, total]}), flush=True)

    settings = {"replicates": replicates}
    try:
        gaitsweep.run(spec, out=out, threads=2, set=settings, progress=progress)
        print(json.dumps({"interrupted": False}), flush=True)
    except KeyboardInterrupt as e:
        print(json.dumps({"interrupted": True, "message": str(e), "last": seen[-1]}), flush=True)
    seen.clear()
    announce[0] = False
    frame = gaitsweep.run(spec, out=out, threads=2, set=settings, progress=progress)
    print(json.dumps({"rows": frame.height, "first": seen[0], "last": seen[-1]}), flush=True)
    """
)


def test_ctrl_c_stops_the_run_cleanly_and_a_second_call_finishes_it(tmp_path: Path, quick: Path) -> None:
    replicates = replicates_for(quick, 8.0, threads=2)
    jobs = replicates * CELLS
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(quick), str(tmp_path / "o"), str(replicates)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None
        running = json.loads(child.stdout.readline())
        assert running["running"][0] >= 2 and running["running"][1] == jobs, running
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        stopped = json.loads(child.stdout.readline())
        waited = time.monotonic() - sent
        finished = json.loads(child.stdout.readline())
        _, errors = child.communicate(timeout=120)
    finally:
        child.kill()
        child.wait()
    assert child.returncode == 0, errors
    assert stopped["interrupted"] is True, stopped
    # Stopped after the jobs in flight, not at the end (a liveness bound:
    # about 0.2 s here, against the seconds the rest of the run would take).
    assert waited < 5.0, f"KeyboardInterrupt came {waited:.2f} s after the signal"
    done_at_stop = stopped["last"][0]
    assert 2 <= done_at_stop < jobs, stopped
    assert f"({jobs - done_at_stop} jobs left)" in stopped["message"], stopped
    # Every job counted when it stopped was recorded: the second call starts from there.
    assert finished["first"] == [done_at_stop, jobs], finished
    assert finished["last"] == [jobs, jobs] and finished["rows"] == jobs, finished
    assert errors == "", "nothing but the results is printed"


def test_progress_is_the_callers_callable_or_nothing(
    tmp_path: Path, quick: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    calls: list[tuple[int, int]] = []
    gaitsweep.run(quick, out=tmp_path / "a", set={"replicates": 1}, progress=lambda d, t: calls.append((d, t)))
    # Called when the run starts, as jobs finish, and at the end.
    assert calls[0] == (0, 9) and calls[-1] == (9, 9), calls
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:])), calls
    gaitsweep.run(quick, out=tmp_path / "b", set={"replicates": 1}, progress=False)
    gaitsweep.simulate(strides=50)
    gaitsweep.plan(quick)
    assert capfd.readouterr() == ("", ""), "nothing is printed"


def test_progress_is_a_tqdm_bar_when_tqdm_is_installed(
    tmp_path: Path, quick: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    gaitsweep.run(quick, out=tmp_path / "a", set={"replicates": 1})
    out, err = capfd.readouterr()
    assert out == "" and "9/9" in err and "job" in err, err


def test_an_exception_of_the_progress_callable_stops_the_run(tmp_path: Path, quick: Path) -> None:
    def fail(done: int, total: int) -> None:
        if done >= 1:
            raise ZeroDivisionError("the caller's own")

    with pytest.raises(ZeroDivisionError, match="the caller's own"):
        gaitsweep.run(quick, out=tmp_path / "o", threads=1, set={"replicates": 2}, progress=fail)
    # What ran is recorded: the next call resumes.
    calls: list[tuple[int, int]] = []
    frame = gaitsweep.run(quick, out=tmp_path / "o", set={"replicates": 2}, progress=lambda d, t: calls.append((d, t)))
    assert frame.height == 18 and 1 <= calls[0][0] < 18, calls


def test_the_command_ends_a_run_on_ctrl_c_as_the_binary_does(tmp_path: Path, quick: Path) -> None:
    """The console script, under a terminal's SIGINT: exit 130, resumable."""
    replicates = replicates_for(quick, 8.0, threads=2)
    exe = Path(sys.executable).parent / "gaitsweep"
    args = [
        str(exe),
        "run",
        str(quick),
        "--out",
        str(tmp_path / "o"),
        "--threads",
        "2",
        "--set",
        f"replicates={replicates}",
    ]
    child = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stderr is not None
        first = child.stderr.readline()  # the progress line of a stderr that is not a terminal
        assert "jobs" in first, first
        time.sleep(0.5)
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        child.kill()
        child.wait()
    assert child.returncode == 130, f"{child.returncode}\n{out}{err}"
    assert (
        "stopping: finishing the jobs in flight" in err and "interrupted; run the same command again to resume" in err
    ), err
    again = subprocess.run(args, capture_output=True, text=True, timeout=600, check=False)
    assert again.returncode == 0, again.stderr
    assert "already done" in again.stdout, again.stdout
