"""Campaigns: thousands of runs of the model, drawn from tolerances and faults, on Dask.

A campaign file (``campaign_file``) says what varies and how it is drawn, and what each
run is (``run_kinds``: an acceptance test, a scenario, an offline flight, an
identification); ``sampling`` draws each sample from the seed and its index alone; a
chunk of samples is one Dask task (``execution``), one fleet run where the kind can,
stored as it finishes (``store``, Parquet); ``report`` summarises and plots the results.
The only layer that imports dask, distributed and pyarrow; it imports the physics, the
file formats, the offline simulator, the aircraft loop and the identification, and
never rclpy.
"""
