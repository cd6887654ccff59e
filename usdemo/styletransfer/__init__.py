"""The ``posture-amplitude`` estimator's method (docs/method.md, "Beyond the paper").

frames     the rotations statistics are taken on: joint-local, the pelvis heading-free
deviation  each joint's mean posture and its frames' deviations from it (tangent vectors)
timing     the speed ratio from gait periods (or motion-energy durations)
footlock   the root translation corrected so that feet O plants do not slide
footik     two-bone leg IK that holds each planted foot after the root correction
"""
