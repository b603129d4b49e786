"""Parameter studies: many scenes as ensembles, in this process or on a Dask cluster."""
