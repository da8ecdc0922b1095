"""The Hand-E driver against the simulated Modbus device, over TCP and over a serial pair:
activation, opening, closing on an object, faults, and the bytes on the wire."""

from __future__ import annotations

import math
import sys
import time

import pytest

from unsnap.errors import HardwareError, MissingDependencyError, NotConnectedError
from unsnap.robots.robotiq import HandE, HandECalibration, HandEConfig
from unsnap.robots.robotiq.sim_device import SimulatedHandE
from unsnap.robots.robotiq.sim_model import HandESimModel

from .conftest import Bench

MPC = HandECalibration().metres_per_count


def test_activates_opens_closes_on_an_object_and_reports_it(bench: Bench):
    with HandE(bench.config) as g:
        assert g.is_connected and g.read_status().activated
        g.open()
        st = g.wait_until_stopped(2.0)
        assert st.width == pytest.approx(0.050) and not st.object_detected and st.fault == ""
        bench.sim.place_object(0.032)
        res = g.close(force=60.0)
        assert res.width == 0.0 and not res.clipped
        st = g.wait_until_stopped(2.0)
        assert st.object_detected and not st.moving
        assert st.width == pytest.approx(0.032, abs=MPC)
        assert st.force_limit == pytest.approx(60.0, abs=0.5)
        # the part is taken out of the fingers: they close on to the request
        t_removed = time.monotonic()
        bench.sim.remove_object()
        st = g.wait_until_stopped(2.0, newer_than=t_removed)
        assert not st.object_detected and st.width == pytest.approx(0.0)
    assert not g.is_connected


def test_surfaces_a_fault_and_recovers_by_reactivation(bench: Bench):
    with HandE(bench.config) as g:
        g.move(0.01, 0.02, 50.0)
        time.sleep(0.05)
        bench.sim.inject_fault(0x0E)
        deadline = time.monotonic() + 3.0
        while not g.read_state().fault and time.monotonic() < deadline:
            time.sleep(0.01)
        st = g.read_state()
        assert "0x0E" in st.fault and "overcurrent" in st.fault and not st.moving
        with pytest.raises(HardwareError, match="overcurrent"):
            g.open()
        g.activate()
        assert g.read_state().fault == ""
        g.open()
        assert g.wait_until_stopped(2.0).width == pytest.approx(0.05)


def test_wire_bytes_match_the_manual_examples(tcp_sim: SimulatedHandE):
    b = Bench(
        tcp_sim,
        HandEConfig(
            transport="tcp", host="127.0.0.1", port=tcp_sim.port, combined_read_write=False
        ),
    )
    with HandE(b.config, trace_packet=b.trace) as g:
        g.close(speed=0.150, force=185.0)
        g.wait_until_stopped(2.0)
    sent = b.sent()
    got = [f for s, f in b.frames if not s]
    # requests, with their CRCs, exactly as printed in the Hand-E manual
    assert bytes.fromhex("090407D00003B1CE") in sent  # read 3 status registers (FC04)
    assert bytes.fromhex("09 10 03E8 0003 06 000000000000 7330") in sent  # reset
    assert bytes.fromhex("09 10 03E8 0003 06 010000000000 72E1") in sent  # activate
    assert bytes.fromhex("09 10 03E8 0003 0130") in got  # FC16 reply
    close_req = [f for f in sent if f[:7] == bytes.fromhex("091003E8000306")][-1]
    assert close_req[7:13] == bytes.fromhex("090000FFFFFF")
    # the final status: activated, go, gOBJ 3, echo 0xFF, fully closed at 230 counts
    last = [f for f in got if f[:3] == bytes.fromhex("090406")][-1]
    assert last[3:9] == bytes.fromhex("F90000FFE600")


def test_fc03_and_fc23_variants(tcp_sim: SimulatedHandE):
    b = Bench(
        tcp_sim, HandEConfig(transport="tcp", host="127.0.0.1", port=tcp_sim.port, read_function=3)
    )
    with HandE(b.config, trace_packet=b.trace) as g:
        g.close()
        assert g.wait_until_stopped(2.0).width == pytest.approx(0.0)
    fcs = {f[1] for f in b.sent()}
    assert fcs == {0x03, 0x17}


def test_never_exceeds_200_requests_per_second(tcp_sim: SimulatedHandE):
    cfg = HandEConfig(transport="tcp", host="127.0.0.1", port=tcp_sim.port, poll_rate_hz=200.0)
    with HandE(cfg) as g:
        n0, t0 = tcp_sim.requests, time.monotonic()
        for i in range(300):  # a 1 kHz loop commanding a new width every tick
            g.move(0.05 * (i % 2), 0.1, 50.0)
            time.sleep(0.001)
        rate = (tcp_sim.requests - n0) / (time.monotonic() - t0)
    assert rate <= 200.0 * 1.05


def test_unchanged_commands_are_not_resent(tcp_sim: SimulatedHandE):
    b = Bench(tcp_sim, HandEConfig(transport="tcp", host="127.0.0.1", port=tcp_sim.port))
    with HandE(b.config, trace_packet=b.trace) as g:
        for _ in range(20):
            g.move(0.02, 0.1, 40.0)
            time.sleep(0.002)
        g.wait_until_stopped(2.0)
    writes = [f for f in b.sent() if f[1] in (0x10, 0x17)]
    assert len(writes) == 3  # reset, activate, one move


def test_clipping_and_refusal(tcp_sim: SimulatedHandE):
    cfg = HandEConfig(transport="tcp", host="127.0.0.1", port=tcp_sim.port)
    with HandE(cfg) as g:
        res = g.move(0.08, 1.0, 500.0)
        assert res.clipped and (res.width, res.speed, res.force) == (0.05, 0.15, 185.0)
        res = g.move(0.02, 0.001, 50.0)
        assert res.clipped and res.speed == pytest.approx(0.02)
        res = g.move(math.nan, 0.1, 50.0)
        assert res.clipped and math.isnan(res.width) and "non-finite" in res.reason


def test_calibrate_learns_the_count_range():
    true_cal = HandECalibration(count_open=6, count_closed=241)
    with SimulatedHandE(HandESimModel(calibration=true_cal, activation_time=0.0)) as sim:
        cfg = HandEConfig(transport="tcp", host="127.0.0.1", port=sim.port)
        with HandE(cfg) as g:
            cal = g.calibrate()
            assert (cal.count_open, cal.count_closed) == (6, 241)
            g.open()
            g.wait_until_stopped(2.0)
            sim.place_object(0.0213)
            g.close()
            assert g.wait_until_stopped(2.0).width == pytest.approx(
                0.0213, abs=true_cal.metres_per_count
            )


def test_wrong_slave_id_gets_no_answer(tcp_sim: SimulatedHandE):
    cfg = HandEConfig(
        transport="tcp", host="127.0.0.1", port=tcp_sim.port, slave_id=3, timeout=0.05, retries=0
    )
    with pytest.raises(HardwareError, match="no answer"):
        HandE(cfg).connect()


def test_lost_link_becomes_a_hardware_error():
    with SimulatedHandE(HandESimModel(activation_time=0.0)) as sim:
        cfg = HandEConfig(
            transport="tcp",
            host="127.0.0.1",
            port=sim.port,
            timeout=0.05,
            retries=0,
            stale_timeout=0.2,
        )
        g = HandE(cfg)
        g.connect()
    time.sleep(0.5)
    with pytest.raises(HardwareError):
        g.read_state()
    g.disconnect()


def test_not_connected():
    g = HandE(HandEConfig())
    assert not g.is_connected
    with pytest.raises(NotConnectedError):
        g.read_state()
    with pytest.raises(NotConnectedError):
        g.move(0.01, 0.1, 50.0)


def test_missing_pymodbus_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pymodbus", None)
    with pytest.raises(MissingDependencyError, match=r"unsnap\[robotiq\]"):
        HandE(HandEConfig(transport="tcp", host="127.0.0.1")).connect()
