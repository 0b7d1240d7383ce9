"""Running studies: lanes planned into vmapped batches and single scenes, run in-process (sharded over
the local JAX devices) or on a Dask cluster, checkpointed into one results file (docs/scenes.md,
"Studies")."""
