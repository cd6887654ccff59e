"""Motion maths the estimators and the metrics share, below both (neither imports the other).

- :mod:`.directions`  each joint's joint-vector direction (paper section 2.2), world-oriented joints
- :mod:`.swing`       joint-vector swings, paper eq. (1)-(2)
- :mod:`.landmarks`   pelvis, legs, feet, head; world positions in metres; joints matched by name
- :mod:`.heading`     which way the body faces, poses in the heading frame
- :mod:`.contacts`    when a foot is planted
- :mod:`.gait`        the gait cycle period
- :mod:`.cycle_timing`  the speed ratio of two clips (gait periods, else motion-energy durations)
- :mod:`.posture_frames`  joint-local rotations with the pelvis heading-free, and the way back
- :mod:`.deviation`   mean posture, deviations from it, amplitude maps in principal axes

The feet stage every estimator's output goes through (root lock, leg IK) is :mod:`usdemo.feet`,
above this package.

Resampling, the change of up axis and joint subsets are operations on a whole Clip:
:mod:`usdemo.clip_ops`.
"""
