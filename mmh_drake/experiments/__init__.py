"""Factorial experiments over tasks: the experiment file, its design, the batch runner and the table.

Modules, one concern each: :mod:`.schema` (the typed, validated :class:`Experiment`),
:mod:`.loader` (experiment TOML -> Experiment), :mod:`.design` (the trials of an experiment
and their seeded replication variation), :mod:`.trial` (one trial in a worker process, with
its per-process cache of Drake objects), :mod:`.runner` (local processes or a
dask.distributed cluster, resumable) and :mod:`.table` (the tidy table, a row per trial).
"""
