"""The ``relation-aware`` built-in estimator (docs/method.md, "Beyond the paper: relation-aware").

relation.py  how related the neutral clip's action is to the target's, from the clips alone
phase.py     where each frame is in its motion: a cycle phase, or the progress of a one-off
profile.py   the deviation as a function of that phase, fitted per joint
plugin.py    estimate / apply and the estimator record
"""
