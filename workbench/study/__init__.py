"""The model-dependence study: methods x models x FAPs, measured, reported, run on Dask."""
