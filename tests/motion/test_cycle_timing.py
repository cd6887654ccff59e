"""usdemo.motion.cycle_timing: the speed ratio from gait periods or motion energy."""
from __future__ import annotations

import numpy as np
import pytest

from usdemo import api, clip_ops
from usdemo.estimators.posture_amplitude import plugin as pa
from usdemo.motion import cycle_timing as timing
from usdemo.testing import humanoid_clips


def test_timing_uses_cycle_periods_not_clip_lengths(clips):
    """E = the same gait holding more cycles: eq. 9 would say 'slower', the period ratio says 1."""
    b, _, t = clips
    two = humanoid_clips(n_cycles=2)[0]
    three = humanoid_clips(n_cycles=3)[0]
    ratio, how = timing.speed_ratio(two, three, 3.0)
    assert how == "period"
    assert ratio == pytest.approx(1.0, abs=0.03)
    c = api.extract(two, three, estimator=pa.NAME)
    assert c.extra["eq9_ratio"] == pytest.approx(1.5, rel=0.05)
    slow = clip_ops.retime(b, int(round(b.n_frames * 1.25)))
    ratio, _ = timing.speed_ratio(b, slow, 3.0)
    assert ratio == pytest.approx(1.25, rel=0.03)
    c = api.extract(b, slow, estimator=pa.NAME)
    assert api.apply(c, t, params={"timing": "period"}).n_frames == round(t.n_frames * ratio)
    assert api.apply(c, t, params={"timing": "eq9"}).n_frames == round(t.n_frames * c.extra["eq9_ratio"])
    assert api.apply(c, t).n_frames == t.n_frames  # the default keeps T's timing (docs/method.md)


def test_energy_duration_for_clips_without_a_cycle(clips):
    b = clips[0]
    still = np.repeat(b.rotations[:1], 20, axis=0)
    padded = b.replace(rotations=np.concatenate([still, b.rotations, np.repeat(b.rotations[-1:], 20, axis=0)]),
                       translations=np.concatenate([np.repeat(b.translations[:1], 20, axis=0), b.translations,
                                                    np.repeat(b.translations[-1:], 20, axis=0)]))
    # the still lead-in and tail do not count
    assert timing.energy_duration(padded) == pytest.approx(timing.energy_duration(b), abs=2 / b.fps)
