"""``proprio-safe reproduce``: the paper's Sec. V experiments run into one report.

Modules: :mod:`.jobs` (what runs, full and quick, as picklable jobs for worker processes),
:mod:`.tables` (results -> rows: paper value, ours, acceptance bound, pass/fail),
:mod:`.report` (report.md and report.html with the figures embedded), :mod:`.cli`.
"""
