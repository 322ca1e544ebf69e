"""``airo-mission tune``: search a mission's T-branch settings for the highest first-attempt rate.

``space`` (what is searched, within the robot's limits), ``objective`` (a
campaign per candidate on shared seeds, and how candidates rank),
``search`` (Optuna's TPE sampler over the campaign executors), ``writer``
(the tuned mission, commented) and ``report`` (the trade-off). docs/tuning.md.
"""
