"""Compile the reference firmware's C (and the sketches) on the host and drive them.

The sketches in ``firmware_protocols/*/firmware/`` keep their framing and checksum code in plain
C (``ob_teapot.c``, ``ob_text_line.c``). `build_harness` compiles exactly those files together
with ``host_harness.c`` (a small stdin/stdout driver), so the tests check the bytes the boards
will send against the Python parsers. `run_on_avr` runs the same driver built for an 8-bit AVR
on simavr; `build_sketch` builds a whole ``.ino`` against the host fakes in ``sketch_host/``.
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware_protocols"
TEAPOT_DIR = FIRMWARE / "mpu6050-dmp" / "firmware" / "ob_mpu6050_teapot"
TEXT_DIRS = (
    FIRMWARE / "text" / "firmware" / "ob_bno055_text",
    FIRMWARE / "text" / "firmware" / "ob_bno08x_text",
)
HARNESS = Path(__file__).with_name("host_harness.c")
SOURCES = (
    TEAPOT_DIR / "ob_teapot.c",
    TEXT_DIRS[0] / "ob_text_line.c",
    TEXT_DIRS[0] / "ob_command.c",
)
#: C files each sketch folder keeps its own copy of (the Arduino IDE compiles only the files
#: in a sketch's folder): the copies must stay identical.
SHARED_C = {
    "ob_text_line": TEXT_DIRS,
    "ob_command": (*TEXT_DIRS, TEAPOT_DIR),
}

#: Warnings that also catch what would go wrong on an 8-bit AVR (int is 16 bits there).
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wsign-conversion")
SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all")

#: Finite floats below 2^32 where the C number formatting and Q14 rounding are easiest to get
#: wrong: signed zeros, rounding boundaries at the 6th decimal, exact ties (k * 2^-7, k odd,
#: round to even), tiny and subnormal values, the largest printable magnitudes.
# fmt: off
EDGE_FLOATS = [
    1.0, -1.0, 0.0, -0.0, 0.9999995, -0.9999995, 0.99999949, 0.0000005, -0.0000005, 0.0000015,
    0.5, 0.70710678, -0.70710678, 1e-7, 1e-38, 1e-45, 2**-22, 2**-21, 123.4567895,
    4294967040.0, -4294967040.0, 65536.25, 3.0e-6,
    0.0078125, -0.0234375, 0.0390625, 1.0078125, -0.9921875, 0.0546875,
]
# fmt: on


def compiler() -> str | None:
    """The C compiler to use ($CC, else gcc, else cc), or None when there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return name
    return None


def _compile(cc: str, out: Path, flags: tuple[str, ...]) -> subprocess.CompletedProcess:
    includes = [f"-I{TEAPOT_DIR}", f"-I{TEXT_DIRS[0]}"]
    command = [cc, *STRICT, "-Werror", "-O2", *flags, *includes, str(HARNESS)]
    command += [str(s) for s in SOURCES]
    return subprocess.run(
        [*command, "-o", str(out), "-lm"], capture_output=True, text=True, timeout=60
    )


def build_harness(cc: str, workdir: Path) -> Path:
    """Compile the harness into ``workdir``: with the address/UB sanitizers where the
    toolchain has them (out-of-bounds writes and undefined shifts fail the run), else without."""
    out = workdir / "ob_host_harness"
    result = _compile(cc, out, SANITIZE)
    if result.returncode != 0:
        result = _compile(cc, out, ())
    if result.returncode != 0:
        raise AssertionError(f"the firmware C does not compile:\n{result.stderr}")
    return out


def f32_bits(v: float) -> str:
    """The IEEE 754 binary32 bit pattern of v (rounded to float32) as 8 hex digits."""
    return struct.pack(">f", np.float32(v)).hex()


class Harness:
    """Runs batches of commands through the compiled harness (see host_harness.c)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def run(self, commands: list[str]) -> list[bytes | None]:
        """One result per command: the bytes produced, or None where the C code refused."""
        result = subprocess.run(
            [str(self.path)],
            input="\n".join(commands) + "\n",
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        )
        return _results(result.stdout.splitlines(), len(commands))


AVR_MCU = "atmega1284p"  #: an 8-bit AVR like the Uno's, with room for many test commands
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def avr_tools() -> tuple[str, str] | None:
    """(avr-gcc, simavr) when both are installed, else None."""
    cc, sim = shutil.which("avr-gcc"), shutil.which("simavr")
    return (cc, sim) if cc and sim else None


def run_on_avr(commands: list[str], workdir: Path) -> list[bytes | None]:
    """Run `commands` through the harness built with avr-gcc, on the simavr simulator.

    The commands are compiled into flash; results come back over the simulated UART, which
    simavr prints with each newline shown as '.' (hex output never contains one).
    """
    cc, sim = avr_tools()
    listing = workdir / "avr_commands.inc"
    text = "".join(f'"{c}\\n"\n' for c in commands)
    assert len(text) < 30_000, "an AVR object must stay under 32 KiB: send fewer commands"
    listing.write_text(text)
    elf = workdir / "ob_avr_harness.elf"
    includes = [f"-I{TEAPOT_DIR}", f"-I{TEXT_DIRS[0]}"]
    define = f'-DOB_AVR_COMMANDS="{listing}"'
    build = subprocess.run(
        [cc, f"-mmcu={AVR_MCU}", *STRICT, "-Werror", "-Wno-overlength-strings", "-Os", define]
        + [*includes, str(HARNESS)]
        + [str(s) for s in SOURCES]
        + ["-o", str(elf)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    if build.returncode != 0:
        raise AssertionError(f"the firmware C does not compile for the AVR:\n{build.stderr}")
    run = subprocess.run(
        [sim, "-m", AVR_MCU, "-f", "16000000", str(elf)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    uart = "".join(
        line
        for line in _ANSI.sub("", run.stdout + run.stderr).splitlines()
        if not line.startswith("Loaded ")
    )
    lines = uart.split(".")
    assert "END" in lines, f"the AVR run did not finish:\n{run.stdout}\n{run.stderr}"
    return _results(lines[: lines.index("END")], len(commands))


#: What host_harness.c prints instead of bytes when the C code misbehaved.
_HARNESS_FAILURES = ("OVERFLOW", "NO-NUL", "NOT-EMPTY", "UNKNOWN")


def _results(lines: list[str], expected: int) -> list[bytes | None]:
    """The harness's output lines as bytes (None for "-", a refusal)."""
    assert len(lines) == expected, f"{len(lines)} results for {expected} commands"
    failures = [line for line in lines if line.startswith(_HARNESS_FAILURES)]
    assert not failures, failures[:5]
    return [None if line == "-" else bytes.fromhex(line) for line in lines]


SKETCH_HOST = Path(__file__).with_name("sketch_host")


def cxx_compiler() -> str | None:
    """The C++ compiler for the sketches ($CXX, else g++, else c++), or None."""
    for name in (os.environ.get("CXX"), "g++", "c++"):
        if name and shutil.which(name):
            return name
    return None


def build_sketch(cc: str, cxx: str, sketch_dir: Path, workdir: Path) -> Path:
    """Compile a sketch's .ino (as the Arduino builder does: C++ with Arduino.h included first)
    with its framing C and the host fakes in ``sketch_host/`` into one host program."""
    out = workdir / sketch_dir.name
    c_sources = sorted(sketch_dir.glob("*.c"))
    objects = []
    for source in c_sources:
        obj = workdir / f"{sketch_dir.name}_{source.stem}.o"
        _check(
            subprocess.run(
                [cc, *STRICT, "-Werror", "-O1", "-c", str(source), "-o", str(obj)],
                capture_output=True,
                text=True,
                timeout=60,
            ),
            source,
        )
        objects.append(str(obj))
    ino = sketch_dir / f"{sketch_dir.name}.ino"
    command = [cxx, "-std=gnu++11", "-Wall", "-Wextra", "-Werror", "-O1", f"-I{SKETCH_HOST}"]
    command += [f"-I{sketch_dir}", "-include", "Arduino.h", "-x", "c++", str(ino), "-x", "none"]
    command += [str(SKETCH_HOST / "sketch_main.cpp"), *objects, "-o", str(out)]
    _check(subprocess.run(command, capture_output=True, text=True, timeout=60), ino)
    return out


def _check(result: subprocess.CompletedProcess, what: Path) -> None:
    if result.returncode != 0:
        raise AssertionError(f"{what.name} does not compile on the host:\n{result.stderr}")


def run_sketch(
    program: Path,
    script: list[tuple[int, float, float, float, float]],
    host: list[tuple[int, bytes]] = (),
):
    """Run a host-built sketch on a scripted sensor, the host sending ``host`` (bytes at a
    simulated millisecond each); (bytes it printed, its stderr)."""
    text = "".join(f"{kind} {w!r} {x!r} {y!r} {z!r}\n" for kind, w, x, y, z in script)
    env = dict(os.environ)
    if host:
        listing = program.with_suffix(".serial-input")
        listing.write_text("".join(f"{ms} {data.hex()}\n" for ms, data in host))
        env["OB_SERIAL_INPUT"] = str(listing)
    result = subprocess.run(
        [str(program)], input=text.encode(), capture_output=True, timeout=60, check=True, env=env
    )
    return result.stdout, result.stderr.decode()
