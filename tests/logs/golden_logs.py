"""Golden outputs of the log commands: seeded input logs and digests of what each command wrote.

The manifest (``golden/manifest.json``) was written by the whole-log decoders that came before
streaming (``python -m tests.logs.golden_logs`` regenerates it from the code of the day); the
streaming commands must give the same bytes (the two witmotion synthetic logs' digests were
written again from the streaming commands when the simulated WitMotion became a factory-fresh
unit, with angle packets instead of quaternions). Inputs are made here, never committed: simulated
devices written with `orientbridge.imusim.synth_log` (garbage between frames, records cut
anywhere, host writes, notes, one corrupt record) and the protocols' committed captures.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
from pathlib import Path

from orientbridge.cli import main
from orientbridge.imusim.synth_log import write_synth_log

HERE = Path(__file__).resolve().parent
MANIFEST = HERE / "golden" / "manifest.json"
FIRMWARE = HERE.parents[1] / "firmware_protocols"
BATCH = ("xsens", "witmotion", "bno08x-rvc", "mpu6050-dmp")
STREAMING = ("vectornav", "mavlink", "um7", "text")
CAPTURES = (
    "xsens/captures/mtdata2_stream_concat.bin",
    "xsens/captures/synthetic_extended_and_ned.bin",
    "xsens/captures/mdata2_number_formats.bin",
    "witmotion/captures/hwt905_4frames.bin",
    "witmotion/captures/synthetic_quaternion_stream.bin",
    "bno08x-rvc/captures/synthetic_stream.bin",
    "mpu6050-dmp/captures/synthetic_sketch_output.bin",
)


def make_inputs(folder: Path) -> dict[str, str]:
    """Write the input logs into ``folder``: {file name: protocol}."""
    out = {}
    for protocol in BATCH + STREAMING:
        name = f"{protocol}.oblog"
        write_synth_log(
            folder / name, protocol, 3.0, 200.0, seed=7, garbage=0.02, max_split=40,
            tx_every=50, notes=2, corrupt_record=30,
        )  # fmt: skip
        out[name] = protocol
    for protocol in BATCH:
        name = f"{protocol}.bin"
        write_synth_log(folder / name, protocol, 3.0, 200.0, seed=8, garbage=0.02)
        out[name] = protocol
    for capture in CAPTURES:
        source = FIRMWARE / capture
        if source.is_file():
            name = "capture-" + source.name
            (folder / name).write_bytes(source.read_bytes())
            out[name] = capture.split("/")[0]
    return out


def run(argv: list[str]) -> bytes:
    """What ``orientbridge ARGV`` wrote to stdout (the return code must be 0)."""
    buf = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", newline="")
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        assert main(argv) == 0, argv
    buf.flush()
    return buf.buffer.getvalue()


def mcap_digest(path: Path) -> str:
    """Digest of an MCAP's messages (topic, times, sequence, data) and its metadata."""
    from mcap.reader import make_reader

    h = hashlib.sha256()
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            head = f"{channel.topic} {message.log_time} {message.publish_time} {message.sequence}"
            h.update(head.encode() + b"\n" + message.data + b"\n")
        f.seek(0)
        for meta in make_reader(f).iter_metadata():
            h.update(json.dumps([meta.name, meta.metadata], sort_keys=True).encode())
    return h.hexdigest()


def outputs(folder: Path, name: str, protocol: str) -> dict[str, str]:
    """{command: digest} for the input ``name`` in ``folder`` (the current directory)."""
    digest = {}
    args = [name, "--protocol", protocol]
    digest["replay-jsonl"] = _sha(run(["replay", *args, "--format", "jsonl"]))
    digest["replay-csv"] = _sha(run(["replay", *args, "--format", "csv"]))
    for fmt in ("jsonl", "csv", "mcap"):
        out = folder / f"{name}.out.{fmt}"
        run(["export", *args, "-o", out.name, "--quiet"])
        digest[f"export-{fmt}"] = mcap_digest(out) if fmt == "mcap" else _sha(out.read_bytes())
        out.unlink()
    return digest


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def compute(folder: Path) -> dict[str, dict[str, str]]:
    here = os.getcwd()
    os.chdir(folder)  # relative names: the outputs hold no machine's paths
    try:
        return {n: outputs(folder, n, p) for n, p in sorted(make_inputs(folder).items())}
    finally:
        os.chdir(here)


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        result = compute(Path(tmp))
    MANIFEST.parent.mkdir(exist_ok=True)
    MANIFEST.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {MANIFEST}: {len(result)} inputs")
