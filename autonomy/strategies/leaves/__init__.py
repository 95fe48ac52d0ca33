"""The py_trees leaves every strategy is built from, grouped by job: perceive, plume search,
moving, decide, declare, recover (their base in ``base``).

Lifecycle (py_trees): configuration in ``__init__`` (so ``osl tree`` renders a tree with no boat),
ports in ``setup(**kwargs)`` (``helm``, ``sensor``, ``belief``, ``record``, ``cpu_clock``), a goal
sent when a move starts, a non-blocking ``update`` and the move cancelled in ``terminate``. The
mission fails when the sensor has sent nothing new for ``sensor_timeout_s`` (``perceive.Sensing``).
"""
