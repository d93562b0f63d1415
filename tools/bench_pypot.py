"""Benchmark: how many of pypot's sync writes never take effect on a pty simulator.

pypot flushes input and output before every packet and sends goals as SYNC WRITE (no reply).
On Linux the bytes a client writes to a pty slave reach the master only when a kernel worker
moves them out of the master's flip buffer (``pty_write`` ->
``tty_insert_flip_string_and_push_buffer``, which queues ``flush_to_ldisc``); a
``tcflush(TCOFLUSH)`` on the slave before that worker has run frees the flip buffer
(``pty_flush_buffer`` -> ``tty_buffer_flush(to, NULL)``), so the sync write is gone before any
reader on the master can see it. How often depends on how soon the worker runs, i.e. on load.

The measurement (issue 12): N sync writes of Goal Position to an MX-28 (ID 1, 1 Mbps), each
followed at once by a read of it; a write is lost when the read does not give it back. Each row
runs with K CPU-bound processes beside it, with no pause or a 2 ms pause between the two packets.

The anchor, measured in the same loop: the same pypot calls against a ``bare`` pty reader with
no simulator at all (one thread blocked on the master, a 74-byte MX-28 memory that stores
writes and answers reads at once, no wire time). The servers take turns, one write and read
each, so both see the same moment's load. What the bare reader loses is the kernel's share;
``ratio`` is the row's loss over the anchor's, so about 1 means the simulator loses nothing of
its own. Rows:

- ``cli``: ``orientbridge simulate servos --pty-link`` as shipped;
- ``tiocpkt`` (optional): the shipped server and bus with the master in packet mode, which
  reports each flush of the slave's output after the fact (counted: one per packet pypot sends,
  whether or not it discarded data; the discarded bytes are not recoverable).

The 1-minute load average is printed beside each row (before -> after): compare rows of one
run, not runs of different days.

    python tools/bench_pypot.py [--writes 1000] [--burners 0,2] [--variants cli,tiocpkt]
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import multiprocessing
import os
import select
import subprocess
import sys
import tempfile
import termios
import time
import tty
from pathlib import Path

VARIANTS = ("cli", "tiocpkt")
BAUD = 1_000_000
MX28_MODEL_NUMBER = 29
_TIOCPKT = getattr(termios, "TIOCPKT", 0x5420)
_TIOCPKT_FLUSHWRITE = 0x02


# --- the servers: one process each -------------------------------------------------------


def _serve_bare(link: str, ready: str) -> None:
    """The anchor: a pty whose master is read by one blocked thread, with no simulator."""
    from orientbridge.dynamixel import packets as pk

    memory = bytearray(74)
    memory[0:2] = MX28_MODEL_NUMBER.to_bytes(2, "little")
    memory[3], memory[30:32] = 1, (2048).to_bytes(2, "little")
    splitter = pk.PacketSplitter(1, expect="instruction")
    master, slave = os.openpty()
    tty.setraw(slave)
    os.symlink(os.ttyname(slave), link)
    Path(ready).write_text("ready\n")
    received = 0
    try:
        while True:
            readable, _, _ = select.select([master, sys.stdin], [], [])
            if sys.stdin in readable:
                break
            for packet in splitter.feed(os.read(master, 4096)):
                params = packet.params
                if packet.instruction == pk.Instruction.SYNC_WRITE:
                    received += 1
                    address, size = params[0], params[1]
                    for k in range(2, len(params), size + 1):
                        if params[k] == 1:
                            memory[address : address + size] = params[k + 1 : k + 1 + size]
                elif packet.instruction == pk.Instruction.WRITE and packet.dxl_id == 1:
                    memory[params[0] : params[0] + len(params) - 1] = params[1:]
                elif packet.instruction == pk.Instruction.READ and packet.dxl_id == 1:
                    data = bytes(memory[params[0] : params[0] + params[1]])
                    os.write(master, pk.encode_status(1, 0, data, protocol=1))
                elif packet.instruction == pk.Instruction.PING and packet.dxl_id == 1:
                    os.write(master, pk.encode_status(1, 0, b"", protocol=1))
    finally:
        os.unlink(link)
        print(f"sync writes received {received}")


def _serve_packet_mode(link: str, ready: str) -> None:
    """The shipped PtyServer and bus with the master in packet mode (``tiocpkt``)."""
    from orientbridge.dxlsim import SimOptions
    from orientbridge.dxlsim.clock import MonotonicClock
    from orientbridge.dxlsim.pty_server import PtyServer

    class Server(PtyServer):
        flushes_seen = 0

        def _read_loop(self) -> None:  # packet mode; the bus is untouched
            bus, master = self.bus, self._master
            fcntl.ioctl(master, _TIOCPKT, (1).to_bytes(4, sys.byteorder))
            while not self._stopping.is_set():
                readable, _, _ = select.select([master, self._wake_r], [], [])
                if self._wake_r in readable:
                    return
                packet = os.read(master, 4097)
                control, data = packet[0], packet[1:]
                if control & _TIOCPKT_FLUSHWRITE:
                    self.flushes_seen += 1
                if data:
                    bus.write(data)
                    with self._replies:
                        self._replies.notify()

    bus = SimOptions.from_query(f"ids=1&model=MX-28&baud={BAUD}").build(BAUD)
    bus.clock = MonotonicClock()
    server = Server(bus, link)
    server.start()
    Path(ready).write_text("ready\n")
    try:
        sys.stdin.read()  # until the benchmark closes our stdin
    finally:
        server.stop()
        print(f"flush reports {server.flushes_seen}")


@contextlib.contextmanager
def served(variant: str, workdir: Path):
    """Start the ``variant``'s server process; yield (link, notes it prints when stopped)."""
    link = workdir / f"dxl-{variant}"
    ready = workdir / f"ready-{variant}"
    if variant == "cli":
        cmd = [sys.executable, "-m", "orientbridge", "simulate", "servos", "--ids", "1",
               "--model", "MX-28", "--baud", str(BAUD), "--pty-link", str(link)]  # fmt: skip
    else:
        cmd = [sys.executable, __file__, "--serve", variant, str(link), str(ready)]
    proc = subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
    )
    notes: list[str] = []
    try:
        deadline = time.monotonic() + 60
        while not (link.exists() and (variant == "cli" or ready.exists())):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"the {variant} server did not start")
            time.sleep(0.05)
        yield link, notes
    finally:
        if variant == "cli":
            proc.terminate()
            proc.communicate(timeout=30)
        else:
            out, _ = proc.communicate(input="", timeout=30)
            notes.extend(line for line in out.splitlines() if line)


# --- the client side ----------------------------------------------------------------------


def _burn() -> None:
    while True:
        pass


@contextlib.contextmanager
def burners(k: int):
    procs = [multiprocessing.Process(target=_burn, daemon=True) for _ in range(k)]
    for p in procs:
        p.start()
    try:
        yield
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.join()


def lost_writes(links: dict[str, Path], n: int, pause_s: float) -> dict[str, tuple[int, int]]:
    """Per server: (sync writes lost, reads that timed out) of ``n`` goal writes each followed
    by a read. The servers take turns, one write and read each, so all see the same load."""
    import pypot.dynamixel as pd

    ios = {name: pd.DxlIO(str(link), baudrate=BAUD, timeout=0.5) for name, link in links.items()}
    counts = {name: [0, 0] for name in links}
    try:
        for io in ios.values():
            io.get_goal_position([1])  # pypot reads the model once, on its first access
        for k in range(n):
            goal = -30.0 + (k % 60)  # degrees; never the previous goal
            for name, io in ios.items():
                io.set_goal_position({1: goal})
                if pause_s:
                    time.sleep(pause_s)
                try:
                    read_back = io.get_goal_position([1])[0]
                except pd.DxlTimeoutError:
                    counts[name][1] += 1
                    continue
                if abs(read_back - goal) > 0.1:
                    counts[name][0] += 1
        return {name: (lost, timeouts) for name, (lost, timeouts) in counts.items()}
    finally:
        for io in ios.values():
            io.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--writes", type=int, default=1000, help="N (default 1000)")
    parser.add_argument("--burners", default="0,2", help="K values, e.g. 0,2 (default)")
    parser.add_argument("--variants", default="cli", help=f"of {', '.join(VARIANTS)} (cli)")
    parser.add_argument("--serve", nargs=3, metavar=("VARIANT", "LINK", "READY"),
                        help=argparse.SUPPRESS)  # fmt: skip
    args = parser.parse_args()
    if args.serve:
        variant, link, ready = args.serve
        _serve_bare(link, ready) if variant == "bare" else _serve_packet_mode(link, ready)
        return
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    for v in variants:
        if v not in VARIANTS:
            parser.error(f"unknown variant {v!r}; choose from {', '.join(VARIANTS)}")
    ks = [int(k) for k in args.burners.split(",")]
    n = args.writes
    print(f"pypot: {n} sync writes to an MX-28 at {BAUD} baud, each followed by a read; "
          f"{os.cpu_count()} CPUs")  # fmt: skip
    print("anchor: a bare pty reader (no simulator) taking turns with each reader")
    header = (f"{'reader':<10}{'K':>3}{'pause':>7}{'lost/N':>11}{'anchor':>11}{'ratio':>7}"
              f"{'timeouts':>10}  load avg 1 min")  # fmt: skip
    print(header)
    print("-" * len(header))
    notes: dict[str, list[str]] = {}
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        links = {}
        for name in ("bare", *variants):
            links[name], notes[name] = stack.enter_context(served(name, Path(tmp)))
        for k in ks:
            for pause_s in (0.0, 0.002):
                with burners(k):
                    load0 = os.getloadavg()[0]
                    counts = lost_writes(links, n, pause_s)
                    load1 = os.getloadavg()[0]
                anchor = counts["bare"][0]
                for variant in variants:
                    lost, timeouts = counts[variant]
                    ratio = f"{lost / anchor:.2f}" if anchor else ("1.00" if not lost else "inf")
                    print(f"{variant:<10}{k:>3}{f'{pause_s * 1000:.0f} ms':>7}"
                          f"{f'{lost}/{n}':>11}{f'{anchor}/{n}':>11}{ratio:>7}"
                          f"{timeouts:>10}  {load0:5.1f} -> {load1:5.1f}")  # fmt: skip
    for name, lines in notes.items():
        for line in lines:
            print(f"  {name}: {line}")


if __name__ == "__main__":
    main()
