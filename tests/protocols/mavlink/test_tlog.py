"""Splitting .tlog files: times and frames agree with pymavlink; damage is skipped and counted."""

from pymavlink import mavutil

from orientbridge.protocols.mavlink import MavlinkParser
from orientbridge.protocols.mavlink.tlog import TlogStats, is_tlog, iter_tlog, read_tlog
from tests.protocols.golden_records import FIRMWARE

TLOG = FIRMWARE / "mavlink" / "captures" / "arducopter_2013-10-13_18-31-24.tlog"
DATA = TLOG.read_bytes()


def test_times_and_frames_agree_with_pymavlink():
    records, stats = read_tlog(TLOG)
    assert stats == TlogStats(records=13382)
    conn = mavutil.mavlink_connection(str(TLOG))
    for t_ns, frame in records:
        msg = conn.recv_msg()
        assert msg is not None
        assert frame == bytes(msg.get_msgbuf())
        assert round(msg._timestamp * 1e6) * 1000 == t_ns
    assert conn.recv_msg() is None


def test_sniffing():
    assert is_tlog(DATA)
    assert not is_tlog(DATA[8:])  # the bare frames are not a .tlog
    assert not is_tlog(b"\xfe" * 64)


def test_damage_in_the_middle_is_skipped_and_counted():
    cut = 200_000
    first = [t for t, _ in iter_tlog(DATA[:cut])]  # records wholly before the damage
    damaged = DATA[:cut] + b"\x00\xfe\x13garbage" * 5 + DATA[cut:]
    stats = TlogStats()
    records = list(iter_tlog(damaged, stats))
    assert stats.resyncs >= 1 and stats.skipped_bytes > 0
    assert [t for t, _ in records][: len(first) - 1] == first[:-1]
    assert len(records) >= 13382 - 2  # at most the records torn by the cut are lost
    parser = MavlinkParser()
    samples = [s for t, f in records for s in parser.feed(f, t)]
    assert len(samples) >= 1977 - 2


def test_torn_tail_is_reported_not_fatal():
    stats = TlogStats()
    records = list(iter_tlog(DATA[:-5], stats))
    assert len(records) == 13381 and stats.truncated_tail > 0


def test_the_log_layer_opens_a_tlog_with_its_times():
    from orientbridge.logs import open_log

    reader = open_log(TLOG)
    assert type(reader).__name__ == "TlogReader" and reader.header.protocol == "mavlink"
    assert reader.header.start_wall_ns == 1381707086437500 * 1000
    records = list(reader)
    assert len(records) == 13382 and records[0].t_ns == 0 and reader.damage == []
    assert all(r.direction == "rx" for r in records)


def test_replaying_a_tlog_gives_the_golden_samples_with_log_times():
    from orientbridge.streaming import SampleReader
    from tests.protocols.golden_records import assert_records_match, load, record

    with SampleReader(f"replay://{TLOG}?speed=max", "mavlink") as reader:
        samples = list(reader)
        got = [record(s) | {"t": reader.seconds(s)} for s in samples]
    assert_records_match(got, load(TLOG.with_suffix(".expected.jsonl")))


def test_damage_is_reported_by_the_reader(tmp_path):
    from orientbridge.logs import open_log

    path = tmp_path / "damaged.tlog"
    path.write_bytes(DATA[:100_000] + b"\xffjunk" * 3 + DATA[100_000:])
    reader = open_log(path)
    assert len(list(reader)) >= 13380 and reader.damage
