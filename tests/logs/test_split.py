"""Split recordings: run.oblog written as run_000.oblog, run_001.oblog, ... cut between
records, each a complete log; several files read back as one log with continuous time."""

import itertools
import json
import os

import pytest

from orientbridge.cli import main
from orientbridge.imusim.synth_log import write_synth_log
from orientbridge.logs import create_log, open_log, open_logs
from orientbridge.logs.split import parse_size, part_path


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    path = tmp_path_factory.mktemp("split") / "orig.oblog"
    write_synth_log(path, "witmotion", 30.0, 100.0, garbage=0.02, max_split=40, tx_every=30,
                    notes=3)  # fmt: skip
    return path


def split_copy(original, folder, **split):
    """The original's records written again through a split writer."""
    source = open_log(original)
    h = source.header
    out = folder / "run.oblog"
    with create_log(out, **split, protocol=h.protocol, baud=h.baud, port=h.port) as w:
        for r in source:
            w.write(r.direction, r.data, r.t_ns)
    return w.paths


@pytest.mark.parametrize("split", [{"split_bytes": 20_000}, {"split_seconds": 4.0},
                                   {"split_bytes": 50_000, "split_seconds": 7.5}])  # fmt: skip
def test_parts_are_complete_logs_and_together_the_whole(original, tmp_path, split):
    paths = split_copy(original, tmp_path, **split)
    assert paths == [part_path(tmp_path / "run.oblog", k) for k in range(len(paths))]
    assert len(paths) > 2 and os.path.basename(paths[1]) == "run_001.oblog"
    want = list(open_log(original))
    got, first = [], None
    for k, path in enumerate(paths):
        part = open_log(path)
        records = list(part)
        assert records and part.damage == [] and part.header.extra["split"]["part"] == k
        offset = part.header.extra["split"]["offset_ns"]
        first = offset if first is None else first
        assert records[0].t_ns == 0  # each part's times start at its first record
        if "split_bytes" in split:
            assert os.path.getsize(path) <= split["split_bytes"]
        if "split_seconds" in split:
            assert records[-1].t_ns < split["split_seconds"] * 1e9
        got += [r._replace(t_ns=r.t_ns + offset - first) for r in records]
    assert got == want  # nothing lost, nothing doubled, times continuous
    assert list(open_logs(paths)) == want


def test_replay_of_the_parts_is_the_replay_of_the_whole(original, tmp_path, capsys):
    paths = split_copy(original, tmp_path, split_bytes=16_000)
    assert main(["replay", str(original), "--format", "jsonl"]) == 0
    whole = capsys.readouterr().out
    assert main(["replay", *paths, "--format", "jsonl"]) == 0
    joined = capsys.readouterr()
    assert joined.out == whole and len(whole.splitlines()) == 3000
    out = tmp_path / "parts.csv"
    assert main(["export", *paths, "-o", str(out), "--quiet"]) == 0
    assert main(["export", str(original), "-o", str(tmp_path / "whole.csv"), "--quiet"]) == 0
    assert out.read_bytes() == (tmp_path / "whole.csv").read_bytes()


def test_no_file_without_a_complete_record(tmp_path):
    with create_log(tmp_path / "empty.oblog", split_bytes=1000) as w:
        pass
    assert w.paths == [] and list(tmp_path.iterdir()) == []
    with create_log(tmp_path / "big.oblog", split_bytes=100) as w:
        for k in range(3):
            w.write("rx", bytes(500), k * 1000)  # each record is over the size alone
    assert [len(list(open_log(p))) for p in w.paths] == [1, 1, 1]


def test_record_cli_splits_and_refuses_bad_values(tmp_path, capsys):
    out = tmp_path / "run.oblog"
    url = "imusim://xsens?rate=200&speed=max&duration=6"
    argv = ["record", "--port", url, "--protocol", "xsens", "-o", str(out)]
    assert main([*argv, "--split-duration", "2"]) == 0
    err = capsys.readouterr().err
    parts = sorted(str(p) for p in tmp_path.glob("run_*.oblog"))
    # 0-2 s, 2-4 s, 4-6 s and the sample at 6.000 s
    assert len(parts) == 4 and not out.exists() and "(4 files)" in err
    assert main(["replay", *parts, "--format", "jsonl"]) == 0
    t = [json.loads(line)["t"] for line in capsys.readouterr().out.splitlines()]
    steps = [b - a for a, b in itertools.pairwise(t)]
    assert len(t) == 1201 and all(s == pytest.approx(0.005) for s in steps)
    for value, said in (("0", "--split-size 100M"), ("10X", "--split-size 100M"),
                        ("-1", "--split-size 100M")):  # fmt: skip
        assert main([*argv, "--split-size", value]) == 2
        assert said in capsys.readouterr().err
    for value in ("-1", "0", "soon"):
        assert main([*argv, "--split-duration", value]) == 2
        assert "--split-duration 3600" in capsys.readouterr().err
    assert main([*argv, "--split-size", "1M"]) == 2  # the parts of the first recording
    assert "exist already" in capsys.readouterr().err


def test_sizes():
    assert parse_size("100M") == 100 << 20 and parse_size("1.5k") == 1536
    assert parse_size("2GiB") == 2 << 30 and parse_size("4096") == 4096
    for bad in ("0", "10X", "-1", "", "M"):
        with pytest.raises(ValueError):
            parse_size(bad)
