"""The ``variance-bbox`` estimator: the Higashi et al. method, equation by equation (docs/method.md).

- :mod:`.plugin`     its parameters, record and hook (the only glue)
- :mod:`.axes`       the latitude/longitude of the swing axes (section 2.3)
- :mod:`.component`  eq. (3)-(5) with their guards, and the posture offsets of section 2.5
- :mod:`.synthesis`  eq. (6)-(8) and the frame-by-frame rebuild of section 2.5, retimed by eq. (9)

Eq. (1)-(2) (the joint-vector swings) and the joint vectors themselves are shared with the
metrics: :mod:`usdemo.motion.swing`, :mod:`usdemo.motion.directions`; eq. (9)'s resampling is
:mod:`usdemo.clip_ops`.
"""
