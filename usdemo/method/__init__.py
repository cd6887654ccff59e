"""The Higashi et al. method, equation by equation (see docs/method.md).

directions  which vector is each joint's "joint vector", which joints are world-oriented
features    eq. (1)-(2) and the latitude/longitude of the rotation axes
component   eq. (3)-(5) with their guards, and the posture offsets of section 2.5
synthesis   eq. (6)-(8) and the frame-by-frame rebuild of section 2.5
timing      eq. (9)
quat        log/exp maps, axis-angle and the prefix product of rotations (the rest is usdemo.rotations)
"""
