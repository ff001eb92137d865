"""File formats: one module per format, each a writer with one signature (see :mod:`.formats`)."""
