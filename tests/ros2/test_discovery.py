"""ROS 2's discovery variables -> the Cyclone DDS configuration (no DDS needed to check it)."""

import xml.etree.ElementTree as ET

import pytest

from orientbridge.net.ros2.discovery import Discovery


def _config(discovery: Discovery) -> ET.Element:
    fragment = discovery.config().split(",")[0]
    return ET.fromstring(fragment)


def test_localhost_is_loopback_only_without_multicast():
    for env in (
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "localhost", "ROS_DOMAIN_ID": "7"},
        {"ROS_LOCALHOST_ONLY": "1"},  # the older variable means the same
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_LOCALHOST_ONLY": "1"},
    ):
        d = Discovery.from_env(env)
        assert d.range == "LOCALHOST" and d.domain_id == int(env.get("ROS_DOMAIN_ID", 0))
        root = _config(d)
        assert root.find("Domain/General/AllowMulticast").text == "false"
        interfaces = root.findall("Domain/General/Interfaces/NetworkInterface")
        assert [i.get("address") for i in interfaces] == ["127.0.0.1"]
        assert interfaces[0].get("multicast") == "false"
        peers = [p.get("address") for p in root.findall("Domain/Discovery/Peers/Peer")]
        assert peers == ["127.0.0.1"]
        assert root.find("Domain/Discovery/ParticipantIndex").text == "auto"


def test_subnet_is_cyclone_default_plus_static_peers():
    assert Discovery.from_env({}).config() is None  # plain DDS discovery on the LAN
    d = Discovery.from_env({"ROS_STATIC_PEERS": "192.168.1.20; robot.local"})
    peers = [p.get("address") for p in _config(d).findall("Domain/Discovery/Peers/Peer")]
    assert peers == ["192.168.1.20", "robot.local"]
    assert _config(d).find("Domain/General") is None  # multicast stays as Cyclone has it


def test_localhost_keeps_loopback_peers_only_and_says_so():
    d = Discovery.from_env(
        {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": "10.0.0.5;127.0.0.2"}
    )
    peers = [p.get("address") for p in _config(d).findall("Domain/Discovery/Peers/Peer")]
    assert peers == ["127.0.0.1", "127.0.0.2"]
    assert any("ignored in LOCALHOST" in n for n in d.notes)


def test_off_and_user_configuration():
    off = _config(Discovery.from_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}))
    assert off.find("Domain/Discovery/ParticipantIndex").text == "none"
    assert off.find("Domain/Discovery/Tag").text.startswith("ros_discovery_off_")
    uri = "file:///etc/cyclone.xml"
    d = Discovery.from_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "CYCLONEDDS_URI": uri})
    assert d.config().endswith("," + uri)  # applied after ours, as ROS 2 does
    assert Discovery.from_env({"CYCLONEDDS_URI": uri}).config() == uri


@pytest.mark.parametrize(
    ("env", "advice"),
    [
        ({"ROS_DOMAIN_ID": "233"}, "0..232"),
        ({"ROS_DOMAIN_ID": "-1"}, "0..232"),
        ({"ROS_DOMAIN_ID": "lab"}, "export ROS_DOMAIN_ID=0"),
        ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LAN"}, "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"),
    ],
)
def test_bad_variables_say_what_to_type(env, advice):
    with pytest.raises(ValueError, match=advice):
        Discovery.from_env(env)


def test_loopback_multicast_flag_is_read_from_the_interface_flags(tmp_path):
    from orientbridge.net.ros2.discovery import loopback_has_multicast_flag

    flags = tmp_path / "flags"
    flags.write_text("0x9\n")  # UP | LOOPBACK, as Linux brings lo up
    assert not loopback_has_multicast_flag(str(flags))
    flags.write_text("0x1009\n")  # ... | MULTICAST
    assert loopback_has_multicast_flag(str(flags))
    assert loopback_has_multicast_flag(str(tmp_path / "absent"))  # not Linux: no probe
