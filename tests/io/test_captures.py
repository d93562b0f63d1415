"""Every capture in firmware_protocols/ with an expected decode: `replay` and `stream` through
replay:// (the live code path) both give the golden JSONL."""

import json
from pathlib import Path

import pytest

from orientbridge import protocols
from orientbridge.cli import main

ROOT = Path(__file__).resolve().parents[2] / "firmware_protocols"
DATA_SUFFIXES = (".bin", ".tlog", ".oblog")


def _captures():
    for expected in sorted(ROOT.glob("*/captures/*.expected.jsonl")):
        stem = expected.name[: -len(".expected.jsonl")]
        for suffix in DATA_SUFFIXES:
            data = expected.with_name(stem + suffix)
            if data.is_file():
                yield pytest.param(expected.parts[-3], data, expected, id=f"{stem}{suffix}")


CAPTURES = list(_captures())


#: Goldens come from independent decoders (float32 sums, another library): values within 1e-6.
TOL = 1e-6


def _same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        return a == pytest.approx(b, rel=TOL, abs=TOL)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _check(out: str, expected: Path):
    got = [json.loads(line) for line in out.splitlines()]
    want = [json.loads(line) for line in expected.read_text().splitlines() if line.strip()]
    assert len(got) == len(want)
    for i, (g, w) in enumerate(zip(got, want, strict=True)):
        assert set(g) == set(w), (i, set(g) ^ set(w))
        for key in w:
            if key == "q":  # q and -q are the same orientation
                sign = 1.0 if sum(x * y for x, y in zip(g[key], w[key], strict=True)) >= 0 else -1.0
                assert _same(g[key], [sign * c for c in w[key]]), (i, g[key], w[key])
                continue
            assert _same(g[key], w[key]), (i, key, g[key], w[key])


def _status(expected) -> int:
    """A capture of control frames only decodes no sample: exit status 1 (docs/cli.md)."""
    return 0 if expected.read_text().strip() else 1


def test_there_are_captures_to_check():
    assert len(CAPTURES) >= 5


@pytest.mark.parametrize(("protocol", "data", "expected"), CAPTURES)
def test_replay_gives_the_expected_decode(protocol, data, expected, capsys):
    if protocol not in protocols.names():
        pytest.skip(f"protocol {protocol} is not on this branch")
    status = main(["replay", str(data), "--protocol", protocol, "--format", "jsonl"])
    assert status == _status(expected)
    _check(capsys.readouterr().out, expected)


@pytest.mark.parametrize(("protocol", "data", "expected"), CAPTURES)
def test_stream_through_replay_url_gives_the_expected_decode(
    protocol, data, expected, capsys, replay_url
):
    if protocol not in protocols.names():
        pytest.skip(f"protocol {protocol} is not on this branch")
    args = ["stream", "--port", replay_url(data), "--protocol", protocol, "--format", "jsonl"]
    assert main(args) == _status(expected)
    _check(capsys.readouterr().out, expected)
