"""Work items on local processes or a Dask cluster, and the resumable column store."""
