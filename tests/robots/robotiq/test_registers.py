"""Register packing of the Hand-E, checked against the manual's worked examples."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from unsnap.robots.robotiq.registers import (
    ACTIVATE,
    RESET,
    FaultSeverity,
    HandECommand,
    HandEStatus,
    describe_fault,
    fault_severity,
)


def _regs(hexbytes: str) -> list[int]:
    b = bytes.fromhex(hexbytes)
    return [int.from_bytes(b[i : i + 2], "big") for i in range(0, len(b), 2)]


def test_activate_and_reset_registers_match_the_manual():
    # manual: "09 10 03 E8 00 03 06 | 01 00 00 00 00 00 | 72 E1" activates
    assert ACTIVATE.to_registers() == _regs("010000000000")
    assert RESET.to_registers() == [0, 0, 0]


def test_close_full_speed_full_force_command():
    cmd = HandECommand(rACT=1, rGTO=1, rPR=255, rSP=255, rFR=255)
    assert cmd.to_registers() == _regs("090000FFFFFF")
    assert HandECommand.from_registers(cmd.to_registers()) == cmd


def test_status_examples_from_the_manual():
    # opening completed: F9 00 | 00 00 | 0D 00
    st_ = HandEStatus.from_registers(_regs("F90000000D00"))
    assert (st_.gACT, st_.gGTO, st_.gSTA, st_.gOBJ, st_.gPO) == (1, 1, 3, 3, 13)
    assert st_.activated and not st_.moving and not st_.object_detected
    # grip completed on an object while closing: B9 00 | 00 FF | BD 00
    st_ = HandEStatus.from_registers(_regs("B90000FFBD00"))
    assert (st_.gOBJ, st_.gPR, st_.gPO) == (2, 255, 189)
    assert st_.object_detected
    # in motion: 39 00 | 00 FF | 0E 0A -> 100 mA
    st_ = HandEStatus.from_registers(_regs("390000FF0E0A"))
    assert st_.moving and st_.current == pytest.approx(0.100)


def test_fault_byte_splits_into_gflt_and_kflt():
    st_ = HandEStatus.from_registers([0x3100, 0x2E00, 0])
    assert (st_.gFLT, st_.kFLT) == (0x0E, 0x2)
    assert "overcurrent" in st_.fault and "kFLT=0x2" in st_.fault
    assert st_.fault_severity is FaultSeverity.MAJOR


def test_fault_table():
    assert describe_fault(0) == ""
    assert fault_severity(0x07) is FaultSeverity.PRIORITY
    assert fault_severity(0x08) is FaultSeverity.MINOR
    assert fault_severity(0x0D) is FaultSeverity.MAJOR
    assert "reset required" in describe_fault(0x0F)


@pytest.mark.parametrize("field,value", [("rPR", 256), ("rSP", -1), ("rACT", 2)])
def test_out_of_range_fields_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        HandECommand(**{field: value})


byte = st.integers(0, 255)
bit = st.integers(0, 1)


@given(bit, bit, bit, bit, byte, byte, byte)
def test_command_round_trip(a, g, t, d, p, s, f):
    cmd = HandECommand(rACT=a, rGTO=g, rATR=t, rARD=d, rPR=p, rSP=s, rFR=f)
    regs = cmd.to_registers()
    assert all(0 <= r <= 0xFFFF for r in regs)
    assert HandECommand.from_registers(regs) == cmd


@given(
    bit,
    bit,
    st.integers(0, 3),
    st.integers(0, 3),
    st.integers(0, 15),
    st.integers(0, 15),
    byte,
    byte,
    byte,
)
def test_status_round_trip(a, g, sta, obj, flt, kflt, pr, po, cu):
    s = HandEStatus(gACT=a, gGTO=g, gSTA=sta, gOBJ=obj, gFLT=flt, kFLT=kflt, gPR=pr, gPO=po, gCU=cu)
    assert HandEStatus.from_registers(s.to_registers()) == s
