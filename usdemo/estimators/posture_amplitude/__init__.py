"""The ``posture-amplitude`` estimator (docs/method.md, "Beyond the paper").

- :mod:`.plugin`     its parameters, record and hook (the only glue)
- :mod:`.component`  estimate: mean posture offset, deviation amplitude map, speed ratio
- :mod:`.synthesis`  apply: the target's own poses with the component added (the host's feet
                     stage, :mod:`usdemo.feet`, then plants the feet)
- :mod:`.frames`     the rotations statistics are taken on: joint-local, the pelvis heading-free
- :mod:`.deviation`  each joint's mean posture and its frames' deviations from it (tangent vectors)
- :mod:`.timing`     the speed ratio from gait periods (or motion-energy durations)
"""
