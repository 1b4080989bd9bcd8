"""The studies layer: experiments and analyses over run folders, above ``batch`` (core <- sim <- batch <- studies).

- :mod:`~covert_sumo.studies.plots`: figures of batch and run folders (``covert-sumo plot``);
- :mod:`~covert_sumo.studies.report`: ``results/REPORT.md`` against the paper (``covert-sumo report``);
- :mod:`~covert_sumo.studies.terrain_study`: the hill-road comparison of Figs. 13-14 (``covert-sumo terrain``).

Nothing in the core, ``sim`` or ``batch`` imports this package.
"""
