"""Running `orientbridge` as a user would, under faults: a subprocess per case, many at once.

A `Case` names the command line, where its stdout goes (a pipe, closed, /dev/full, a reader that
leaves after one line), an optional signal and when to send it, the exit status docs/cli.md
promises and what stderr must say. `run_cases` runs them in parallel (they mostly wait on
simulated devices) and returns every broken promise at once, so one run shows the whole matrix.

Signals "at 0.1 s / 0.5 s" are sent that long after the start, but never before the command's
own handlers are in (read from /proc/PID/status, where SIGTERM becomes a caught signal): before
that moment the interpreter itself is starting, which no program controls. A loaded machine thus
moves the signal later into the imports, never before the command exists.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ENV = {k: v for k, v in os.environ.items() if k != "ORIENTBRIDGE_TRACEBACK"}
ENV.update(PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
PY = [sys.executable, "-m", "orientbridge"]
#: parallel subprocesses: they mostly wait on simulated devices and their own pacing
WORKERS = 4


@dataclass
class Result:
    status: int | None
    out: str
    err: str
    pid: int


@dataclass
class Case:
    """One command line under one fault, and what the contract promises for it."""

    name: str
    argv: list[str]
    status: int
    #: stdout: "pipe" (read all), "closed" (>&-), "full" (> /dev/full), "head" (read one line,
    #: then close the pipe, as `| head -1`)
    stdout: str = "pipe"
    sig: int | None = None
    #: seconds after the start (handlers in first), "line" (after the first stdout line),
    #: "err:TEXT" (once stderr says TEXT), "file:PATH" (once PATH holds some records), or a
    #: threading.Event (once another part of the test sets it)
    at: float | str | threading.Event | None = None
    #: set when the first stdout line arrives (another part of the test may wait for it)
    started: threading.Event | None = None
    err_has: tuple[str, ...] = ()
    out_has: tuple[str, ...] = ()
    #: seconds more after ``at`` (e.g. into a move once it has begun)
    delay: float = 0.0
    #: further checks on the result (and anything the case set up); return a failure or None
    check: Callable[[Result], str | None] | None = None
    #: seconds the command may take (killed after); the moment of a signal is waited for up
    #: to 20 s less. Generous: a loaded CI machine starts a niced Python slowly
    timeout: float = 150.0
    cwd: Path | None = None
    #: run at a lower priority (nice 10): a case whose timing does not matter yields the CPU to
    #: the control loops and servo simulators whose replies are due within milliseconds
    background: bool = False
    result: Result | None = field(default=None, repr=False)


def handlers_in(pid: int) -> bool:
    """Whether process ``pid`` catches SIGTERM (orientbridge's contract is installed)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        return False
    return False


def run(case: Case) -> Result:
    """Run ``case`` to its end and return what it did."""
    cmd = [*PY, *case.argv]
    if case.background and shutil.which("nice"):
        cmd = ["nice", "-n", "10", *cmd]  # nice execs the command: the same PID
    if case.stdout in ("closed", "full"):
        redirect = ">&-" if case.stdout == "closed" else ">/dev/full"
        cmd = ["sh", "-c", f'exec "$@" {redirect}', "sh", *cmd]
    out_pipe = subprocess.PIPE if case.stdout in ("pipe", "head") else None
    start = time.monotonic()
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=out_pipe,
        stderr=subprocess.PIPE,
        env=ENV,
        cwd=case.cwd or ROOT,
    )
    out_lines: list[bytes] = []
    err_chunks: list[bytes] = []
    first_line = threading.Event()
    err_seen = threading.Condition()

    def read_out():
        for line in proc.stdout:
            out_lines.append(line)
            first_line.set()
            if case.started is not None:
                case.started.set()
            if case.stdout == "head":
                proc.stdout.close()  # the reader leaves after one line, as `| head -1`
                return
        first_line.set()

    def read_err():
        for chunk in iter(lambda: proc.stderr.read1(4096), b""):
            with err_seen:
                err_chunks.append(chunk)
                err_seen.notify_all()
        with err_seen:
            err_chunks.append(b"")
            err_seen.notify_all()

    readers = [threading.Thread(target=read_err, daemon=True)]
    if out_pipe is not None:
        readers.append(threading.Thread(target=read_out, daemon=True))
    for t in readers:
        t.start()
    try:
        if case.sig is not None:
            _wait_for_moment(case, proc, start, first_line, err_chunks, err_seen)
            time.sleep(case.delay)
            if proc.poll() is None:
                proc.send_signal(case.sig)
        status = proc.wait(timeout=case.timeout)
        if status < 0:  # ended by the signal itself (it came as the command finished): a shell
            status = 128 - status  # reports 128 + its number, as for a handled one
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        status = None
    for t in readers:
        t.join(timeout=5)
    out = b"".join(out_lines).decode(errors="replace")
    err = b"".join(err_chunks).decode(errors="replace")
    return Result(status, out, err, proc.pid)


def _wait_for_moment(case, proc, start, first_line, err_chunks, err_seen) -> None:
    patience = max(case.timeout - 20, case.timeout / 2)
    deadline = start + patience
    if isinstance(case.at, threading.Event):  # another part of the test may take long (load)
        case.at.wait(timeout=patience)
    elif isinstance(case.at, int | float):
        while not handlers_in(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.002)
        pause = start + case.at - time.monotonic()
        if pause > 0:
            time.sleep(pause)
    elif case.at == "line":
        first_line.wait(timeout=patience)
    elif isinstance(case.at, str) and case.at.startswith("file:"):
        path = Path(case.at[5:])
        while proc.poll() is None and time.monotonic() < deadline:
            if path.exists() and path.stat().st_size > 1024:  # the header and some records
                return
            time.sleep(0.01)
    elif isinstance(case.at, str) and case.at.startswith("err:"):
        text = case.at[4:].encode()
        with err_seen:
            err_seen.wait_for(
                lambda: text in b"".join(err_chunks) or (err_chunks and err_chunks[-1] == b""),
                timeout=patience,
            )


def verdict(case: Case, result: Result) -> str | None:
    """What the case broke of the contract, or None."""
    problems = []
    if "Traceback" in result.err:
        problems.append("a traceback on stderr")
    if result.status != case.status:
        problems.append(f"exit status {result.status}, promised {case.status}")
    problems += [f"stderr lacks {text!r}" for text in case.err_has if text not in result.err]
    problems += [f"stdout lacks {text!r}" for text in case.out_has if text not in result.out]
    if case.check is not None and not problems:
        try:
            extra = case.check(result)
        except AssertionError as exc:  # a read-back that failed is a broken promise too
            extra = f"check failed: {exc}".splitlines()[0]
        if extra:
            problems.append(extra)
    if not problems:
        return None
    tail = "\n      ".join(result.err.strip().splitlines()[-6:])
    return f"{case.name}: {'; '.join(problems)}\n      stderr: {tail}"


def run_cases(cases: list[Case], workers: int = WORKERS) -> list[str]:
    """Run ``cases`` in parallel (``workers`` at a time, in order when 1); the broken
    promises, one paragraph per case."""
    names = [c.name for c in cases]
    assert len(set(names)) == len(names), "case names must be unique"

    def judged(case: Case) -> str | None:
        case.result = run(case)
        return verdict(case, case.result)  # at once: a check may read devices the case left

    with ThreadPoolExecutor(max_workers=workers) as pool:
        return [problem for problem in pool.map(judged, cases) if problem]


def run_matrix(
    background: list[Case], lanes: list[list[Case]], scenarios: list[Callable[[], list[str]]] = ()
) -> list[str]:
    """``background`` cases (at a lower priority, `WORKERS` at a time) while each lane of
    ``lanes`` runs its cases in order (a lane shares one simulated device) and each scenario
    (a function returning broken promises) runs in its own thread, all at once."""
    for case in background:
        case.background = True
    failures: list[str] = []
    jobs = [lambda cases=lane: run_cases(cases, 1) for lane in lanes] + list(scenarios)
    threads = [threading.Thread(target=lambda job=job: failures.extend(job())) for job in jobs]
    for t in threads:
        t.start()
    failures += run_cases(background)
    for t in threads:
        t.join()
    return failures


DISK_FULL = re.compile(r"disk full: (\S+) keeps (\d+) records \(([\d.]+) s\)")
IN_USE = re.compile(r"(\S+) is in use by another program \(PID (\d+)")
