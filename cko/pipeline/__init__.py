"""Stage 4, the pipeline: catalogs of designs, batch entries, the batch summary, the command line.

* :mod:`~cko.pipeline.catalog`: catalogs of specs (the workflow's only catalog loader);
* :mod:`~cko.pipeline.batch`: one catalog entry solved, fabricated or analysed, never stopping a batch;
* :mod:`~cko.pipeline.summary`: the batch's summary table (CSV and HTML);
* :mod:`~cko.pipeline.figures`: the paper's unit figures;
* :mod:`~cko.pipeline.cli`: ``cko``, a thin layer over the Python API.

Only ``workflow/`` knows Snakemake; it calls these functions.
"""
