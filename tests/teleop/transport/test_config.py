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


def _auth(tmp_path, operators=()):
    from unsnap.teleop.transport.credentials import LinkAuth

    d = tmp_path / "accepts.txt"
    d.write_text("operator:pw\n")
    return LinkAuth("controller", "secret", d, operators)


def test_the_controllers_credentials_become_usrpwd_and_a_default_deny_acl(tmp_path):
    link = LinkConfig(listen=("tcp/0.0.0.0:7447",), auth=_auth(tmp_path, ("operator",)))
    s = link.zenoh_settings()
    assert s["transport/auth/usrpwd"] == {
        "user": "controller",
        "password": "secret",
        "dictionary_file": str(tmp_path / "accepts.txt"),
    }
    acl = s["access_control"]
    assert acl["enabled"] and acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    # Only the operators' subject may put on the hand key; anyone in may subscribe.
    assert rules["operator-commands"] == {
        "id": "operator-commands",
        "permission": "allow",
        "flows": ["ingress"],
        "messages": ["put"],
        "key_exprs": ["unsnap/cell0/hand", "unsnap/cell0/estop", "unsnap/cell0/control"],
    }
    pol = {tuple(p["rules"]): p["subjects"] for p in acl["policies"]}
    assert pol[("operator-commands",)] == ["operators"]
    subjects = {x["id"]: x for x in acl["subjects"]}
    assert subjects["operators"]["usernames"] == ["operator"]
    assert all(r["permission"] == "allow" for r in acl["rules"])
    assert not any("put" in r["messages"] and "ingress" in r["flows"] for r in acl["rules"][1:])
    assert "hand commands from 'operator' only" in link.describe()
    # Written out for a log, the password is not.
    assert "secret" not in zenoh_config_json(link) and "***" in zenoh_config_json(link)
    assert (
        json.loads(zenoh_config_json(link, redact=False))["transport"]["auth"]["usrpwd"]["password"]
        == "secret"
    )


def test_an_operator_station_authenticates_without_an_acl(tmp_path):
    s = LinkConfig(connect=("tcp/10.0.0.2:7447",), auth=_auth(tmp_path)).zenoh_settings()
    assert "transport/auth/usrpwd" in s and "access_control" not in s


@pytest.mark.parametrize(
    ("endpoints", "loopback"),
    [
        (("tcp/127.0.0.1:7447",), True),
        (("tcp/127.3.2.1:7447", "udp/localhost:9"), True),
        (("tcp/[::1]:7447",), True),
        (("tcp/0.0.0.0:7447",), False),
        (("tcp/127.0.0.1:7447", "tcp/192.168.1.2:7447"), False),
        (("tcp/127.example.com:7447",), False),  # a name, not an address
    ],
)
def test_loopback_only(endpoints, loopback):
    assert LinkConfig(listen=endpoints).loopback_only is loopback


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("not json", None),
        ("[1]", None),
        ('{"password": "x", "dictionary_file": "d"}', "user"),
        ('{"user": "op", "password": "", "dictionary_file": "d.txt"}', "password"),
        ('{"user": "op", "password": "x", "dictionary_file": "none.txt"}', "dictionary_file"),
        ('{"user": "o p", "password": "x", "dictionary_file": "d.txt"}', "user"),
    ],
)
def test_a_bad_credentials_file_names_the_field(tmp_path, text, field):
    from unsnap.errors import ConfigError
    from unsnap.teleop.transport.credentials import LinkAuth

    (tmp_path / "d.txt").write_text("a:b\n")
    f = tmp_path / "c.json"
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        LinkAuth.load(f)
    assert str(f) in str(e.value)
    if field is not None:
        assert field in str(e.value)
