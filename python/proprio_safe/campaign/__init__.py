"""Campaigns: many seeded closed-loop runs described by one TOML spec, run on a local process
pool or on Ray, with the results as a resumable Parquet table.

Modules, each importing only those before it: :mod:`.axes` (axis definitions and their
values), :mod:`.templates` (parametrised scene templates), :mod:`.inputs` (row parameters to
experiment inputs), :mod:`.spec` (the spec file and its expansion into rows), :mod:`.runs`
(one row -> one result row, a pure function of the row), :mod:`.table` (the Parquet result
store), :mod:`.backends` (local pool, Ray), :mod:`.driver` (resume, progress, writing as runs
finish), :mod:`.summary` (tables and plots per axis) and :mod:`.cli` (the ``proprio-safe
campaign`` command). Nothing is imported here, so the CLI stays fast to start. See
docs/campaigns.md.
"""
