"""Endpoints, namespace and staleness limits are validated with messages naming the field."""

import json

import pytest

from unsnap.errors import ConfigError
from unsnap.teleop.transport.config import FreshnessConfig, LinkConfig, zenoh_config_json


def test_peer_mode_with_explicit_endpoints_and_no_scouting():
    link = LinkConfig(listen=["tcp/0.0.0.0:7447"], connect=("tcp/[::1]:7448",), connect_timeout=2)
    s = link.zenoh_settings()
    assert s["mode"] == "peer"
    assert s["scouting/multicast/enabled"] is False and s["scouting/gossip/enabled"] is False
    assert s["listen/endpoints"] == ["tcp/0.0.0.0:7447"]
    assert s["connect/endpoints"] == ["tcp/[::1]:7448"]
    assert s["connect/timeout_ms"] == 2000 and s["connect/exit_on_failure"] is True
    tree = json.loads(zenoh_config_json(link))
    assert tree["scouting"]["multicast"]["enabled"] is False
    assert link.key("hand") == "unsnap/cell0/hand"


def test_the_settings_are_accepted_by_zenoh():
    zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh not installed")
    cfg = zenoh.Config()
    for path, value in LinkConfig(listen=("tcp/127.0.0.1:7447",)).zenoh_settings().items():
        cfg.insert_json5(path, json.dumps(value))
    got = json.loads(cfg.get_json("scouting/multicast/enabled"))
    assert got is False


@pytest.mark.parametrize(
    "bad",
    ["127.0.0.1:7447", "tcp/127.0.0.1", "tcp/127.0.0.1:0", "tcp/127.0.0.1:70000", "http/x:1", ""],
)
def test_bad_endpoints_name_the_field_and_the_form(bad):
    with pytest.raises(ConfigError, match=r"transport\.connect\[0\].*PROTO/HOST:PORT"):
        LinkConfig(connect=(bad,))


def test_a_side_with_no_endpoint_is_refused():
    with pytest.raises(ConfigError, match="at least one listen or connect endpoint"):
        LinkConfig()


@pytest.mark.parametrize("ns", ["unsnap/*", "/lead", "trail/", "a//b", "sp ace", "x$y"])
def test_namespaces_must_be_plain_key_expressions(ns):
    with pytest.raises(ConfigError, match=r"transport\.namespace"):
        LinkConfig(listen=("tcp/127.0.0.1:7447",), namespace=ns)


def test_timeouts_and_staleness_limits_are_range_checked():
    with pytest.raises(ConfigError, match="connect_timeout"):
        LinkConfig(connect=("tcp/h:1",), connect_timeout=0)
    with pytest.raises(ConfigError, match="max_age"):
        FreshnessConfig(max_age=0.0)
    with pytest.raises(ConfigError, match="max_lag"):
        FreshnessConfig(max_lag=-1.0)
