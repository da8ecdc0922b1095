"""The simulated Hand-E's dynamics, driven with explicit time (no bus, no threads)."""

from __future__ import annotations

import pytest

from unsnap.robots.robotiq.calibration import HandECalibration
from unsnap.robots.robotiq.registers import ACTIVATE, RESET, HandECommand, HandEStatus
from unsnap.robots.robotiq.sim_model import HandESimModel

CAL = HandECalibration()


def status(m: HandESimModel, t: float) -> HandEStatus:
    return HandEStatus.from_registers(m.read_registers(t))


def write(m: HandESimModel, cmd: HandECommand, t: float) -> None:
    m.write_registers(0, cmd.to_registers(), t)


def activated(t: float = 0.0) -> HandESimModel:
    m = HandESimModel(activation_time=0.1, t0=t)
    write(m, RESET, t)
    write(m, ACTIVATE, t)
    assert status(m, t + 0.05).gSTA == 1
    assert status(m, t + 0.1).gSTA == 3
    return m


def go(pr: int, sp: int = 255, fr: int = 128) -> HandECommand:
    return HandECommand(rACT=1, rGTO=1, rPR=pr, rSP=sp, rFR=fr)


def test_activation_takes_its_time():
    m = activated()
    s = status(m, 0.2)
    assert s.gACT == 1 and s.gSTA == 3 and s.gFLT == 0


def test_closes_at_the_requested_speed():
    m = activated()
    write(m, go(255, sp=0), 1.0)  # slowest: 20 mm/s over a 50 mm stroke -> 2.5 s
    mid = status(m, 2.25)
    assert mid.gOBJ == 0 and mid.gCU > 0
    assert CAL.count_to_width(mid.gPO) == pytest.approx(0.025, abs=CAL.metres_per_count)
    assert status(m, 3.49).gOBJ == 0
    end = status(m, 3.51)
    assert end.gOBJ == 3 and end.gPO == CAL.count_closed and end.gPR == 255


def test_stops_on_an_object_while_closing_and_resumes_when_it_is_removed():
    m = activated()
    m.place_object(0.030)
    write(m, go(255), 1.0)
    s = status(m, 2.0)
    assert s.gOBJ == 2 and CAL.count_to_width(s.gPO) == pytest.approx(
        0.030, abs=CAL.metres_per_count
    )
    assert s.gCU > 10  # squeezing
    m.remove_object(2.0)
    assert status(m, 2.01).gOBJ == 0
    assert status(m, 3.0).gOBJ == 3


def test_inside_object_stops_the_fingers_while_opening():
    m = HandESimModel(activation_time=0.0, initial_width=0.0)
    write(m, ACTIVATE, 0.0)
    m.place_object(0.020, inside=True)
    write(m, go(0), 0.1)
    s = status(m, 1.0)
    assert s.gOBJ == 1 and CAL.count_to_width(s.gPO) == pytest.approx(
        0.020, abs=CAL.metres_per_count
    )


def test_object_smaller_than_the_request_is_not_touched():
    m = activated()
    m.place_object(0.010)
    write(m, go(CAL.width_to_count(0.020)), 1.0)
    assert status(m, 2.0).gOBJ == 3


def test_go_before_activation_is_refused_with_0x07():
    m = HandESimModel()
    write(m, HandECommand(rGTO=1, rPR=255), 0.0)
    s = status(m, 0.5)
    assert s.gFLT == 0x07 and s.gPO == CAL.count_open


def test_go_during_activation_is_delayed_with_0x05_then_executed():
    m = HandESimModel(activation_time=0.2)
    write(m, ACTIVATE, 0.0)
    write(m, go(255), 0.05)
    assert status(m, 0.1).gFLT == 0x05
    s = status(m, 0.21)
    assert s.gFLT == 0 and s.gSTA == 3
    assert status(m, 2.0).gOBJ == 3


def test_major_fault_stops_until_reset():
    m = activated()
    write(m, go(255, sp=0), 1.0)
    m.inject_fault(0x0E, 1.5)
    s = status(m, 1.5)
    pos = s.gPO
    assert s.gFLT == 0x0E and s.gSTA == 0
    write(m, go(0), 1.6)  # ignored
    assert status(m, 3.0).gPO == pos
    write(m, RESET, 3.0)
    write(m, ACTIVATE, 3.0)
    s = status(m, 3.2)
    assert s.gFLT == 0 and s.gSTA == 3


def test_minor_fault_survives_reset_until_cleared():
    m = activated()
    m.inject_fault(0x08, 1.0)
    write(m, RESET, 1.1)
    write(m, ACTIVATE, 1.1)
    assert status(m, 1.5).gFLT == 0x08
    m.clear_fault(1.6)
    write(m, go(255), 1.7)
    assert status(m, 1.7).gFLT == 0


def test_communication_watchdog_reports_0x09_once():
    m = HandESimModel(comm_timeout=1.0)
    status(m, 0.5)
    assert status(m, 2.0).gFLT == 0x09
    assert status(m, 2.1).gFLT == 0


def test_only_minor_or_major_faults_can_be_injected():
    with pytest.raises(ValueError):
        HandESimModel().inject_fault(0x07, 0.0)
