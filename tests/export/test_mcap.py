"""MCAP export read back with the mcap reader: Foxglove's schema names, fields, times, bytes."""

import base64
import json

import numpy as np
import pytest

from orientbridge.cli import main
from orientbridge.export import export_log
from orientbridge.logs import RX, open_log
from orientbridge.rotation import quat_rotate

from .conftest import FIRMWARE

reader_mod = pytest.importorskip("mcap.reader", reason="the mcap extra is not installed")


def read_mcap(path):
    with open(path, "rb") as f:
        reader = reader_mod.make_reader(f)
        messages = [
            (channel.topic, schema, channel, message, json.loads(message.data))
            for schema, channel, message in reader.iter_messages(log_time_order=False)
        ]
        f.seek(0)
        metadata = {m.name: m.metadata for m in reader_mod.make_reader(f).iter_metadata()}
    return messages, metadata


def by_topic(messages, topic):
    return [m for m in messages if m[0] == topic]


def test_foxglove_schemas_topics_and_log_times(xsens_log, tmp_path, capsys):
    out = tmp_path / "x.mcap"
    assert main(["export", str(xsens_log), "--protocol", "xsens", "-o", str(out)]) == 0
    assert "501 on /orientbridge/tf" in capsys.readouterr().err
    messages, metadata = read_mcap(out)
    start = open_log(xsens_log).header.start_wall_ns
    tf = by_topic(messages, "/orientbridge/tf")
    imu = by_topic(messages, "/orientbridge/imu")
    assert len(tf) == len(imu) == 501
    _, schema, channel, _, body = tf[0]
    assert schema.name == "foxglove.FrameTransform" and schema.encoding == "jsonschema"
    assert channel.message_encoding == "json"
    props = json.loads(schema.data)["properties"]
    fields = {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
    assert set(props) == fields
    assert set(props["rotation"]["properties"]) == set("xyzw")
    assert set(body) == set(props) and body["parent_frame_id"] == "world"
    assert body["child_frame_id"] == "imu_link" and body["translation"] == {"x": 0, "y": 0, "z": 0}
    pose = by_topic(messages, "/orientbridge/pose")[0]
    assert pose[1].name == "foxglove.PoseInFrame" and pose[4]["frame_id"] == "world"
    # log times are the recording's: wall-clock start + t; timestamps agree with log times
    for (_, _, _, msg_tf, tf_body), (_, _, _, msg_imu, rec) in zip(tf, imu, strict=True):
        assert msg_tf.log_time == msg_imu.log_time == start + round(rec["t"] * 1e9)
        stamp = tf_body["timestamp"]
        assert stamp["sec"] * 1_000_000_000 + stamp["nsec"] == msg_tf.log_time
        w, x, y, z = rec["q"]  # xsens: ENU/FLU, so tf rotation = q reordered x, y, z, w
        assert [tf_body["rotation"][k] for k in "xyzw"] == pytest.approx([x, y, z, w], abs=1e-12)
    # the samples are the JSONL objects
    jsonl = tmp_path / "x.jsonl"
    export_log(xsens_log, jsonl, "xsens")
    assert [m[4] for m in imu] == [json.loads(x) for x in jsonl.read_text().splitlines()]
    assert metadata["orientbridge"]["protocol"] == "xsens"
    times = [m[3].log_time for m in messages]
    assert times == sorted(times)


def test_raw_topic_holds_every_serial_byte(xsens_log, tmp_path):
    out = tmp_path / "x.mcap"
    export_log(xsens_log, out, "xsens")
    messages, _ = read_mcap(out)
    raw = by_topic(messages, "/orientbridge/raw")
    assert raw[0][1].name == "orientbridge.RawBytes"
    got = b"".join(base64.b64decode(m[4]["data"]) for m in raw if m[4]["direction"] == "rx")
    want = b"".join(r.data for r in open_log(xsens_log) if r.direction == RX)
    assert got == want and all(m[4]["length"] == len(base64.b64decode(m[4]["data"])) for m in raw)


def test_ned_device_tf_is_re_expressed_in_enu_flu(mavlink_log, tmp_path):
    out = tmp_path / "m.mcap"
    export_log(mavlink_log, out, "mavlink")
    messages, _ = read_mcap(out)
    tf = by_topic(messages, "/orientbridge/tf")
    imu = by_topic(messages, "/orientbridge/imu")
    assert len(tf) == len(imu) > 50
    ned_to_enu = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    for t, s in zip(tf, imu, strict=True):
        r = t[4]["rotation"]
        q_tf = (r["w"], r["x"], r["y"], r["z"])
        # body forward (FRD x = FLU x) and down (FRD z = -FLU z) point the same way in the world
        for frd, flu in (((1, 0, 0), (1, 0, 0)), ((0, 0, 1), (0, 0, -1))):
            world_ned = quat_rotate(s[4]["q"], frd)
            assert quat_rotate(q_tf, flu) == pytest.approx(ned_to_enu @ world_ned, abs=1e-9)


def test_damage_and_notes_reach_the_log_topic_and_metadata(xsens_log, tmp_path):
    damaged = tmp_path / "torn.oblog"
    damaged.write_bytes(xsens_log.read_bytes()[:-50])
    out = tmp_path / "torn.mcap"
    report = export_log(damaged, out, "xsens")
    assert report.damage and report.samples < 501
    messages, metadata = read_mcap(out)
    logs = by_topic(messages, "/orientbridge/log")
    assert logs and logs[0][1].name == "foxglove.Log" and "damaged" in logs[0][4]["message"]
    assert "damaged tail" in metadata["orientbridge"]["damage"]
    assert len(by_topic(messages, "/orientbridge/tf")) == report.samples


def test_untimed_capture_gets_wire_times(tmp_path):
    capture = FIRMWARE / "bno08x-rvc" / "captures" / "synthetic_stream.bin"
    out = tmp_path / "rvc.mcap"
    report = export_log(capture, out, "bno08x-rvc")
    messages, metadata = read_mcap(out)
    imu = by_topic(messages, "/orientbridge/imu")
    assert len(imu) == report.samples >= 8 and metadata["orientbridge"]["timed"] == "false"
    times = np.array([m[3].log_time for m in imu])
    # RVC frames are 19 bytes at 115200 baud: 10 bits per byte
    assert np.diff(times).min() >= 19 * 10 * 1e9 / 115200 - 1
    assert all(m[4]["t"] is None for m in imu)


@pytest.mark.parametrize("suffix", [".oblog", ".bin"])
def test_messages_made_a_slice_of_samples_at_a_time_are_the_same(tmp_path, suffix, monkeypatch):
    """The writer turns a chunk's samples into messages a slice at a time (memory): the
    messages, their order (raw records and notes in the same places), times and sequence
    numbers are those of whole chunks."""
    from orientbridge.export import mcap_file
    from orientbridge.imusim.synth_log import write_synth_log

    log = tmp_path / f"run{suffix}"
    write_synth_log(log, "xsens", 10.0, 200.0, garbage=0.01, max_split=100)
    whole, sliced = tmp_path / "whole.mcap", tmp_path / "sliced.mcap"
    export_log(log, whole, "xsens")
    monkeypatch.setattr(mcap_file, "SAMPLES_AT_ONCE", 7)
    export_log(log, sliced, "xsens")

    def listed(path):
        messages, _ = read_mcap(path)
        return [(m[0], m[3].log_time, m[3].sequence, m[3].data) for m in messages]

    got = listed(sliced)
    assert got == listed(whole)
    assert sum(topic == "/orientbridge/tf" for topic, *_ in got) > 1500
    assert suffix == ".bin" or sum(topic == "/orientbridge/raw" for topic, *_ in got) > 1500


def test_chunks_are_zstd_frames_with_checksums_and_the_data_crc_holds(xsens_log, tmp_path):
    """The official reader validates the data section's CRC; each chunk is a zstd frame with
    its content checksum (the chunk CRC is 0, "not computed"), so a flipped byte is caught."""
    import zstandard
    from mcap.records import Chunk, DataEnd
    from mcap.stream_reader import StreamReader

    out = tmp_path / "x.mcap"
    export_log(xsens_log, out, "xsens")
    with open(out, "rb") as f:
        records = list(StreamReader(f, validate_crcs=True, emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert chunks and any(isinstance(r, DataEnd) and r.data_section_crc for r in records)
    for chunk in chunks:
        assert chunk.compression == "zstd" and chunk.uncompressed_crc == 0
        assert zstandard.get_frame_parameters(chunk.data).has_checksum
        data = zstandard.ZstdDecompressor().decompress(chunk.data)
        assert len(data) == chunk.uncompressed_size
    torn = bytearray(chunks[0].data)
    torn[len(torn) // 2] ^= 0x40
    with pytest.raises(zstandard.ZstdError):
        zstandard.ZstdDecompressor().decompress(bytes(torn))
