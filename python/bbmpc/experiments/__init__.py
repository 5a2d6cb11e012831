"""The studies the ``bbmpc`` CLI runs, built on the library one level up.

* :mod:`.common` — controllers by name, transition specs, and the one fly-and-average loop;
* :mod:`.table3` — the paper's maneuver set and the circle (Table 3, the main job);
* :mod:`.table1` — Table 1 against minimum-snap and CasADi minimum-time references;
* :mod:`.tuning` — the PID gain sweep behind the baseline;
* :mod:`.compensation` — calibration, the compensation-mode comparison, the Fig. 8 sweep;
* :mod:`.rotorpy` — the same in RotorPy;
* :mod:`.crazyflow` — the same in Crazyflow;
* :mod:`.campaign` — the Monte Carlo campaign under faults.
"""
