"""The paper's design study (Sec. 2.4, Tables 2-9, Figs. 3-8), resumable: ``python -m ocp.study``.

The default grid is the SPEC one: 7 configurations x 8 gear ratios (0.5 .. 2.25) x 4 conditions
(0.5, 1.0, 1.5 m/s level; 0.5 m/s on a 4 deg slope) = 224 cases. Every (configuration, gear) is
one continuation chain (``ocp.continuation``), cut into tasks at the recorded speeds:

    level 0.1 .. 0.5 m/s --> level 0.6 .. 1.0 --> level 1.1 .. 1.5
                    \\--> slope 1 deg at 0.1 .. 0.5 m/s, then 2, 3, 4 deg

Each task warm-starts from the Solution its predecessor returned, so the numbers are those of
one uninterrupted chain, wherever the tasks run. Tasks run on worker slots: local worker processes
(``--workers N``, default) or the workers of a Dask cluster (``--scheduler ADDRESS``). A worker
builds one LeverOCP per configuration and keeps it (the build is the expensive part); the client
sends each task preferably to a slot that already holds its configuration.

Storage (``--out DIR``): ``cases/<config>/<case>.npz`` (SPEC result file) or ``<case>.failed.json``
(IPOPT status of the step that broke the chain), each written atomically by the client the moment
its task returns; ``index.json``/``index.csv`` list them. A rerun loads every
case file that validates and belongs to the same configuration (parameters + EMA surface + mesh)
and solves only the rest, so a killed study loses no finished case and never trusts a partial
file (temporary files never carry a case name).

Modules, in data-flow order: ``grid`` (the validated grid), ``run`` (tasks, the worker's OCP
cache, backends, the scheduler), ``store`` (case files and the index), ``paper`` (the paper's
grid, tables and figure cases), ``report`` (tables, comparison, findings), ``figures``,
``__main__`` (the CLI).
"""
