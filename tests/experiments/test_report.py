"""The summary's 95th percentile of the peak force and the post-release oscillation
table (issue 21), on records built by hand."""

import dataclasses
import math

import numpy as np
import pytest

from unsnap.experiments.methods import AUTOTUNE, PROPOSED
from unsnap.experiments.report import peaks_table, summarise
from unsnap.experiments.trial import TrialRecord


def _record(method, seed, peak, osc):
    required = {
        f.name: math.nan
        for f in dataclasses.fields(TrialRecord)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    }
    required.update(
        method=method.name,
        seed=seed,
        dual_arm=True,
        affordance=True,
        hybrid=True,
        success=True,
        failure=None,
        failure_reason=None,
        failure_note=None,
        deviation_scaled=[],
        peak_mount_force_disassembly_N=peak,
    )
    return TrialRecord(**required, post_release_oscillations=osc)


def test_p95_and_oscillations_per_method():
    peaks = np.arange(60.0, 100.0, 2.0)  # 20 trials
    recs = [_record(PROPOSED, i, p, float(i % 3)) for i, p in enumerate(peaks)]
    recs += [_record(AUTOTUNE, i, p - 20.0, 0.0) for i, p in enumerate(peaks)]
    sp, sa = summarise(recs, [PROPOSED, AUTOTUNE])
    assert sp["peak_mount_force_disassembly_N"]["p95"] == pytest.approx(np.percentile(peaks, 95))
    assert sa["peak_mount_force_disassembly_N"]["p95"] == pytest.approx(
        np.percentile(peaks, 95) - 20.0
    )
    assert sp["post_release_oscillations"]["max"] == 2.0
    assert sa["post_release_oscillations"]["max"] == 0.0
    md = "\n".join(peaks_table([sp, sa]))
    assert f"| proposed | {np.percentile(peaks, 95):.1f} | 98.0 |" in md
    assert "| autotune |" in md and "| 0 |" in md
