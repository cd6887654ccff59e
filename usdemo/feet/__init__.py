"""Feet that do not slide, for any estimator's output: the stage the host runs after ``apply``.

    import usdemo.feet
    o = usdemo.feet.plant(target, output, "planted")   # -> Clip

- :mod:`.stage`  :func:`plant`: when there is something to do, and the order of the passes
- :mod:`.lock`   the root's horizontal path corrected so that planted feet do not slide
- :mod:`.ik`     two-bone leg IK that holds each planted ankle after the root correction
- :mod:`.space`  skeleton space in world metres, with the stage's up axis

The host runs it as the built-in post-process ``feet`` (:mod:`usdemo.postprocess`; ``--feet
planted|target|off``). It imports only the clip, kinematics, rotations and the shared motion
maths (:mod:`usdemo.motion`), never an estimator or a metric.
"""
from .stage import IK_MAX, IK_PASSES, IK_UNTIL, PLANT_MODES, SMOOTHING, has_feet, plant, unchanged

__all__ = ["IK_MAX", "IK_PASSES", "IK_UNTIL", "PLANT_MODES", "SMOOTHING", "has_feet", "plant", "unchanged"]
