"""Batches: the sweep's specification and its chunked, resumable, local or Dask execution."""
