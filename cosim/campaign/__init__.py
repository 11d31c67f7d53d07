"""Monte Carlo campaigns: one run per (sample, law), on dask.distributed, every finished run kept.

docs/design.md section 11.

- :mod:`.spec` reads a campaign spec (TOML) into a :class:`~.spec.CampaignSpec`, one-line errors naming the key;
- :mod:`.distributions` and :mod:`.sampling` turn the spec's seed into the samples (pure functions);
- :mod:`.validate` checks every sampled name against the FMUs' port declarations, before anything runs;
- :mod:`.tasks` is the one place that calls the co-simulation (:func:`~.tasks.run_task`);
- :mod:`.store` writes each finished task at once (one Parquet file per task) and consolidates the tables;
- :mod:`.guard` keeps one model version per table: workers and rows of other code than the client's are refused;
- :mod:`.execute` runs the tasks on a LocalCluster or an existing Dask scheduler, with a progress bar;
- :mod:`.collect` writes each result as it arrives and watches the scheduler and the workers;
- :mod:`.stats`, :mod:`.report` and :mod:`.figures` make the campaign report;
- :mod:`.cli` adds ``tailsitter campaign`` and ``tailsitter campaign-report``.
"""
