"""Parts of the contract checked in-process, where a subprocess adds nothing: the README's
record-then-replay row, the help texts, the demo's words and order of events, the view's stall
message in page mode."""

from __future__ import annotations

import io

from orientbridge.cli import main
from orientbridge.cli._contract import EXIT_CODES
from orientbridge.gimbal.controller import Goal
from orientbridge.gimbal.follow import CycleStatus
from orientbridge.gimbal.live import LiveView


def test_the_readmes_record_then_replay_row_needs_no_protocol(tmp_path, capsys):
    """record takes the protocol from an imusim://NAME port; replay, plot and export then
    read it from the log's header."""
    log = tmp_path / "run.oblog"
    assert main(["record", "--port", "imusim://xsens?duration=2&speed=max", "-o", str(log)]) == 0
    capsys.readouterr()
    assert main(["replay", str(log), "--format", "jsonl"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 201
    assert main(["export", str(log), "-o", str(tmp_path / "run.csv")]) == 0
    assert "201 samples" in capsys.readouterr().err
    assert main(["plot", str(log), "-o", str(tmp_path / "run.png")]) == 0
    assert "201 samples" in capsys.readouterr().err


def test_every_help_ends_with_the_exit_codes_and_lists_the_protocols(capsys):
    for argv in (["follow", "-h"], ["stream", "-h"], ["servos", "scan", "-h"], ["convert", "-h"]):
        assert main(argv) == 0
        out = capsys.readouterr().out
        assert all(f"  {code:<4} " in out for code, _ in EXIT_CODES), argv
        assert "docs/cli.md" in out
    assert main(["follow", "-h"]) == 0
    out = capsys.readouterr().out
    # the names with their device families, where follow's --protocol help points
    assert "xsens" in out and "Xsens MTi" in out and "auto" in out and "stream -h" not in out


def _status(t, *, locked=False, flipped=False, events=()):
    goal = Goal(0.0, 1.5, locked=locked, flipped=flipped)
    return CycleStatus(t, goal, 0.0, 1.5, 0.01, 0.0, True, False, list(events))


def test_demo_rows_show_events_in_the_order_they_happen():
    """Inside the gimbal lock the tilt wanders past 90 deg before the controller settles the
    solution (its 'solution switched' event, when the lock ends): the rows say over-the-top
    from that event on, not a row before it."""
    out = io.StringIO()
    view = LiveView(out, interval=0.0)
    view(_status(0.0))
    view(_status(0.1, locked=True, flipped=True, events=["gimbal lock: tilt within 4.7 deg"]))
    view(_status(0.2, flipped=True, events=["solution switched to over the top"]))
    view(_status(0.3, flipped=True))
    lines = out.getvalue().splitlines()
    locked_row = next(line for line in lines if line.rstrip().endswith("LOCK"))
    switched = next(i for i, line in enumerate(lines) if "solution switched" in line)
    first_over = next(i for i, line in enumerate(lines) if line.endswith("over-the-top"))
    assert "over-the-top" not in locked_row and switched < first_over


def test_demo_says_its_tilt_limits_as_limits(capsys):
    assert main(["demo", "--duration", "0.5", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "tilt limits -30 to 165 deg" in out and "reaches" not in out


def test_the_views_page_mode_reports_no_imu_stall():
    """Page mode waits for a drag: no 'IMU stalled ... check --protocol' while the IMU streams."""
    from orientbridge.view.gimbal_drive import _TargetSource

    class Feed:
        reader = None

    source = _TargetSource(Feed())
    assert source.stall_text(0.5, 0) is None
    source.set_mode("imu")
    assert "IMU stalled for 0.5 s" in source.stall_text(0.5, 10)


def test_force_over_a_split_recording_replaces_all_its_parts(tmp_path, capsys):
    """A split recording over the parts of an earlier one is refused with every part
    untouched; with --force the earlier parts all go (a fourth old part must not be read as
    part of the new three-part recording), and the new parts replay as one log."""
    out = tmp_path / "run.oblog"
    url = "imusim://xsens?rate=200&speed=max&duration=6"
    argv = ["record", "--port", url, "--protocol", "xsens", "-o", str(out)]
    assert main([*argv, "--split-duration", "1.6"]) == 0  # 0-1.6, ..., 4.8-6.0: four parts
    old = {p.name: p.read_bytes() for p in tmp_path.glob("run_*.oblog")}
    assert len(old) == 4
    capsys.readouterr()
    assert main([*argv, "--split-duration", "3"]) == 2
    assert "--force" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in tmp_path.glob("run_*.oblog")} == old
    assert main([*argv, "--split-duration", "3", "--force"]) == 0
    assert "removed" in capsys.readouterr().err
    parts = sorted(str(p) for p in tmp_path.glob("run_*.oblog"))
    assert [p.rsplit("/", 1)[-1] for p in parts] == [
        "run_000.oblog",
        "run_001.oblog",
        "run_002.oblog",
    ]
    assert main(["replay", *parts, "--format", "jsonl"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 1201


def test_plot_and_export_detect_a_raw_captures_protocol(tmp_path, capsys):
    """--protocol auto on a raw capture (no header to name it): detected from its bytes, as
    replay does, for the derived files too."""
    from orientbridge.imusim.synth_log import write_synth_log

    raw = tmp_path / "capture.bin"
    write_synth_log(raw, "witmotion", 2.0, 50.0)
    assert main(["plot", str(raw), "--protocol", "auto", "-o", str(tmp_path / "p.png")]) == 0
    err = capsys.readouterr().err
    assert "detected witmotion" in err and (tmp_path / "p.png").stat().st_size > 0
    assert main(["export", str(raw), "--protocol", "auto", "-o", str(tmp_path / "e.jsonl")]) == 0
    assert "detected witmotion" in capsys.readouterr().err
    assert len((tmp_path / "e.jsonl").read_text().splitlines()) > 50
