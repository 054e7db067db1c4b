"""Campaigns of closed-loop runs on Dask: ``spec`` (the TOML spec and its runs), ``worker``
(what a worker runs, reusing its FMUs), ``results`` (rows on disk, resume, summary, figure),
``cli`` (``helifmu-campaign``)."""
