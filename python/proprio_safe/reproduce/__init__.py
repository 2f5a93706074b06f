"""``proprio-safe reproduce``: every experiment of the paper's Sec. V in one report.

The experiments themselves live in :mod:`proprio_safe.experiments` and carry their own
acceptance checks; this package only plans their runs (:mod:`.plan`), runs them in parallel
processes (:mod:`.execute`), combines the runs of each experiment (:mod:`.assemble`), sets the
checks next to the paper's values (:mod:`.paper`, :mod:`.tables`) and writes
``<out>/report.md``, ``<out>/report.html`` and ``<out>/report.json`` (:mod:`.render`).
Layers import one way: cli -> run -> plan, execute, assemble, tables, render; tables -> paper.
"""
