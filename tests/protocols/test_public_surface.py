"""The public surface of `orientbridge.protocols` and its neighbours, pinned across layouts.

Users import the module paths of the flat layout (``orientbridge.protocols.xsens``,
``...bno08x_shtp``, ``...tlog``, ...): each keeps importing and exposes the public names it
defined there, as the same objects the family packages define (one class per protocol, so the
registry never sees two). The registry finds the built-in parsers in the family packages and
third-party ones through the entry-point group; each parser class keeps its public hooks.
"""

import importlib
from importlib.metadata import EntryPoint

import pytest

from orientbridge import protocols
from orientbridge.protocols.base import Parser

#: The public names each module of the flat layout defined (``orientbridge.protocols.NAME``).
FLAT_MODULES = {
    "base": "Parser ParserStats Quat Sample Vec3",
    "batch": (
        "ChunkDecoder SampleBatch Selection as_array chunk_fields empty_batch field_view "
        "normalise pair_positions prefix_sums rows select_frames zyx_to_quat"
    ),
    "bno055": (
        "BUS_OVER_RUN Bno055Driver Bno055Parser CHIP_ID FIELDS FROM_CONFIG_S FUSION_MODES G "
        "MAX_LENGTH MODES POWER_ON_S PROTOCOLS Q14 READ REG_ACC REG_CALIB_STAT REG_CHIP_ID "
        "REG_EUL REG_GRV REG_GYR REG_LIA REG_MAG REG_OPR_MODE REG_PAGE_ID REG_QUA REG_TEMP "
        "REG_UNIT_SEL REPLY_DATA REPLY_STATUS Reply Request START STATUS TO_CONFIG_S "
        "UNIT_SEL_RESET WRITE WRITE_SUCCESS read_request write_request"
    ),
    "bno055_sim": "Quat SimulatedBno055 SimulatedBno055Port spin",
    "bno08x_rvc": "ACCEL_SCALE ANGLE_SCALE Bno08xRvcParser FRAME_LEN HEADER PROTOCOLS frame",
    "bno08x_shtp": (
        "Bno08xShtpDriver Bno08xShtpParser CH_COMMAND CH_CONTROL CH_EXECUTABLE CH_GYRO_RV "
        "CH_INPUT CH_WAKE CONTINUATION ESCAPE EXEC_RESET_COMPLETE FLAG PROTOCOLS Q10 Q12 Q14 "
        "REPORT_BASE_TIMESTAMP REPORT_COMMAND_RESPONSE REPORT_GET_FEATURE_RESPONSE "
        "REPORT_GYRO_INTEGRATED_RV REPORT_IDS REPORT_LENGTHS REPORT_PRODUCT_ID_REQUEST "
        "REPORT_PRODUCT_ID_RESPONSE REPORT_SET_FEATURE REPORT_TIMESTAMP_REBASE "
        "ROTATION_VECTOR_REPORTS UART_BUFFER_STATUS UART_SHTP encode_rotation_vector "
        "set_feature_command shtp_packet uart_escape uart_frame uart_unescape"
    ),
    "detect": (
        "COMMON_BAUD_RATES Candidate Detection DetectionError SURE_FRAMES detect detect_port "
        "rank score sniff sniffable"
    ),
    "drivers": "DeviceNotResponding",
    "frames": "axes_matrix frame_quat to_ros_enu_flu",
    "mavlink": (
        "MSG_ATTITUDE MSG_ATTITUDE_QUATERNION MavlinkParser PROTOCOLS STX_V1 STX_V2 "
        "crc16_mcrf4xx encode_attitude encode_attitude_quaternion"
    ),
    "mavlink_messages": "MESSAGES",
    "mip": (
        "FILTER_SET MIPParser PROTOCOLS SENSOR_SET STANDARD_GRAVITY SYNC encode_packet "
        "encode_sample fletcher16"
    ),
    "mpu6050_dmp": (
        "FRAME_LEN HEADER Mpu6050DmpParser Mpu6050DmpStarter NORM_TOLERANCE PROTOCOLS Q14 TAIL "
        "frame"
    ),
    "text": "MAX_LINE PROTOCOLS TextParser encode_line encode_sample parse_columns",
    "tlog": "LOG_READERS TlogReader TlogStats is_tlog iter_tlog read_tlog",
    "um7": (
        "DREG_EULER_PHI_THETA DREG_EULER_PSI DREG_EULER_TIME DREG_GYRO_PROC_X DREG_HEALTH "
        "DREG_QUAT_AB DREG_QUAT_CD DREG_QUAT_TIME DREG_TEMPERATURE EULER_SCALE PROTOCOLS "
        "PT_COMMAND_FAILED PT_HAS_DATA PT_HIDDEN PT_IS_BATCH QUAT_SCALE RATE_SCALE SYNC "
        "UM7Parser encode_euler encode_packet encode_sample"
    ),
    "vectornav": (
        "BINARY_FIELDS MAX_SENTENCE PROTOCOLS VectorNavParser crc16_xmodem encode_ascii "
        "encode_binary encode_sample"
    ),
    "witmotion": (
        "ACCEL ACCEL_SCALE ANGLE ANGLE_SCALE FRAME_LEN GYRO GYRO_SCALE HEADER MAG PROTOCOLS "
        "QUAT QUAT_SCALE TEMP_SCALE TIME WitMotionParser packet"
    ),
    "xsens": (
        "ACCELERATION BARO_PRESSURE CLIP_FLAGS DELTA_Q DELTA_V EULER_ANGLES FLOAT_KEYS FRAMES "
        "FRAME_BITS FREE_ACCELERATION Layout MAGNETIC_FIELD MASTER_BID MAX_EXT_LEN "
        "MESSAGE_NAMES MTDATA2 PACKET_COUNTER PREAMBLE PROTOCOLS QUATERNION RATE_OF_TURN "
        "ROTATION_MATRIX SAMPLE_TIME_COARSE SAMPLE_TIME_FINE STATUS_BYTE STATUS_WORD "
        "TEMPERATURE UINT_KEYS XsensParser build_sample checksum compile_layout extract_fields "
        "floats item xbus_frame"
    ),
}
#: What ``from orientbridge.protocols.NAME import *`` gave where the module set ``__all__``
#: (elsewhere: all of its public names).
STAR_EXPORTS = {
    "bno055": "Bno055Driver Bno055Parser Reply Request read_request write_request",
    "bno055_sim": "SimulatedBno055 SimulatedBno055Port spin",
    "bno08x_shtp": "Bno08xShtpDriver Bno08xShtpParser ROTATION_VECTOR_REPORTS "
    "encode_rotation_vector set_feature_command shtp_packet uart_escape uart_frame uart_unescape",
    "drivers": "DeviceNotResponding",
    "mavlink": "MavlinkParser crc16_mcrf4xx encode_attitude encode_attitude_quaternion",
    "mip": "MIPParser PROTOCOLS encode_packet encode_sample fletcher16",
    "text": "PROTOCOLS TextParser encode_line encode_sample parse_columns",
    "tlog": "LOG_READERS TlogReader TlogStats is_tlog iter_tlog read_tlog",
    "um7": "PROTOCOLS UM7Parser encode_euler encode_packet encode_sample",
    "vectornav": "PROTOCOLS VectorNavParser crc16_xmodem encode_ascii encode_binary encode_sample",
}

#: protocol -> (flat module, parser class, the class's public attributes beyond `ScanningParser`'s)
PARSER_CLASSES = {
    "bno055": (
        "bno055",
        "Bno055Parser",
        "driver_class expire_request feed_tx last_reply max_norm_error mode page pending "
        "replies tx_skipped_bytes unanswered unit_sel unsolicited",
    ),
    "bno08x-rvc": ("bno08x_rvc", "Bno08xRvcParser", "decode_batch find_frames"),
    "bno08x-shtp": (
        "bno08x_shtp",
        "Bno08xShtpParser",
        "buffer_status driver_class imu incomplete_packets max_norm_error max_packet "
        "product_id resets transport",
    ),
    "mavlink": (
        "mavlink",
        "MavlinkParser",
        "component_id crc_extra messages signature_errors signing_key system_id "
        "unsigned_frames unverifiable_frames",
    ),
    "mip": ("mip", "MIPParser", ""),
    "mpu6050-dmp": ("mpu6050_dmp", "Mpu6050DmpParser", "decode_batch driver_class find_frames"),
    "text": ("text", "TextParser", "body_frame checksum columns header time_unit world"),
    "um7": ("um7", "UM7Parser", ""),
    "vectornav": ("vectornav", "VectorNavParser", "allow_unchecked"),
    "witmotion": (
        "witmotion",
        "WitMotionParser",
        "accel decode_batch device_t encode_angles find_frames gyro mag temp_c",
    ),
    "xsens": ("xsens", "XsensParser", "bus_id decode_batch last_error"),
}
#: the protocols `imusim://` can stream (the BNO055 is polled: it sends nothing unasked)
SIMULABLE = sorted(set(PARSER_CLASSES) - {"bno055"})

#: Names of the other public entries the layout must not change.
NEIGHBOURS = {
    "orientbridge.imusim": "Motion SimulatedImu get_motion names simulable_protocols",
    "orientbridge.imusim.motions": "Motion get_motion names",
    "orientbridge.ports": "URL_HANDLER_PACKAGE open_port",
    "orientbridge.protocols": "ENTRY_POINT_GROUP Parser ParserStats Sample get_parser "
    "get_protocol names register",
}


@pytest.fixture
def fresh_registry(monkeypatch):
    """An empty, not yet loaded registry (restored after the test)."""
    monkeypatch.setattr(protocols, "_REGISTRY", {})
    monkeypatch.setattr(protocols, "_loaded", False)


@pytest.mark.parametrize("module", sorted(FLAT_MODULES))
def test_every_flat_module_path_imports_and_exposes_its_names(module):
    mod = importlib.import_module(f"orientbridge.protocols.{module}")
    missing = [name for name in FLAT_MODULES[module].split() if not hasattr(mod, name)]
    assert missing == [], f"orientbridge.protocols.{module} lost {missing}"
    starred: dict = {}
    exec(f"from orientbridge.protocols.{module} import *", starred)
    assert set(STAR_EXPORTS.get(module, FLAT_MODULES[module]).split()) <= set(starred)


@pytest.mark.parametrize("name", sorted(PARSER_CLASSES))
def test_each_parser_class_is_the_registered_one_with_its_hooks(name):
    module, class_name, attributes = PARSER_CLASSES[name]
    mod = importlib.import_module(f"orientbridge.protocols.{module}")
    cls = getattr(mod, class_name)
    assert protocols.get_protocol(name) is cls and cls.name == name
    assert [a for a in attributes.split() if not hasattr(cls, a)] == []
    assert (cls.encode_sample is not None) == (name in SIMULABLE)
    assert [cls] == mod.PROTOCOLS


@pytest.mark.parametrize("name", sorted(PARSER_CLASSES))
def test_each_family_is_a_package_whose_modules_define_its_classes(name):
    """The parser class is defined in a module of its family's package (not in a flat module of
    `protocols/`, not in the package's ``__init__``); its simulated device in the family's
    ``sim``; its driver and set-up conversation in the same package."""
    cls = protocols.get_protocol(name)
    package, _, module = cls.__module__.rpartition(".")
    family = importlib.import_module(package)
    assert package.rpartition(".")[0] == protocols.__name__ and hasattr(family, "__path__")
    assert cls in family.PROTOCOLS
    assert not importlib.import_module(cls.__module__).__file__.endswith("__init__.py")
    assert module not in ("sim", "setup", "driver"), f"{name}: parser defined in {module}"
    assert cls.simulator.__module__ == f"{package}.sim"
    for hook in ("driver_class", "setup_class"):
        if getattr(cls, hook, None) is not None:
            assert getattr(cls, hook).__module__.rpartition(".")[0] == package, hook


@pytest.mark.parametrize("entry", sorted(NEIGHBOURS))
def test_the_neighbouring_public_entries_keep_their_names(entry):
    mod = importlib.import_module(entry)
    assert [n for n in NEIGHBOURS[entry].split() if not hasattr(mod, n)] == []


def test_the_rotation_core_keeps_its_names():
    import orientbridge.rotation as rotation

    for name in ("quat_mul", "quat_rotate", "slerp", "to_xyzw", "from_xyzw", "Orientation"):
        assert name in rotation.__all__ and hasattr(rotation, name)


@pytest.mark.usefixtures("fresh_registry")
def test_discovery_finds_the_built_in_families():
    assert protocols.names() == sorted(PARSER_CLASSES)


class _ThirdPartyParser(Parser):
    """Stands for a parser another package ships (it is never fed here)."""

    name = "third-party-test"


@pytest.mark.usefixtures("fresh_registry")
def test_discovery_also_loads_the_entry_point_group(monkeypatch):
    entry = EntryPoint(
        "third-party-test", f"{__name__}:_ThirdPartyParser", protocols.ENTRY_POINT_GROUP
    )
    asked = []

    def entry_points(group):
        asked.append(group)
        return [entry] if group == protocols.ENTRY_POINT_GROUP else []

    monkeypatch.setattr(protocols, "entry_points", entry_points)
    assert protocols.names() == sorted([*PARSER_CLASSES, "third-party-test"])
    assert protocols.get_protocol("third-party-test") is _ThirdPartyParser
    assert asked == [protocols.ENTRY_POINT_GROUP]


@pytest.mark.usefixtures("fresh_registry")
def test_a_name_loads_only_the_family_it_begins_with(monkeypatch):
    """A command that decodes one protocol imports that family alone (no entry-point scan);
    listing the names, or a name no family begins with, loads them all."""
    asked = []
    monkeypatch.setattr(protocols, "entry_points", lambda group: asked.append(group) or [])
    assert protocols.get_protocol("bno08x-rvc").name == "bno08x-rvc"
    assert sorted(protocols._REGISTRY) == ["bno08x-rvc", "bno08x-shtp"] and asked == []
    with pytest.raises(ValueError, match=r"unknown protocol 'nope'; known protocols: .*xsens"):
        protocols.get_protocol("nope")
    assert asked == [protocols.ENTRY_POINT_GROUP]
    assert protocols.names() == sorted(PARSER_CLASSES)
