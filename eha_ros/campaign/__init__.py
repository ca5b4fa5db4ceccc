"""Campaigns: thousands of runs of the model, drawn from tolerances and faults, on Dask.

A campaign file (``campaign_file``) says what varies and how it is drawn, and what each
run is (``run_kinds``: an acceptance test, a scenario); ``sampling`` draws each sample
from the seed and its index alone; a chunk of samples is one fleet run and one Dask
task (``execution``), stored as it finishes (``store``, Parquet); ``report`` summarises
and plots the results. The only layer that imports dask, distributed and pyarrow; it
imports the physics, the file formats and the offline simulator, and never rclpy.
"""
