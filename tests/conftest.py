"""Test configuration.

Under CI (``CI`` set in the environment) hypothesis runs derandomised, so a
submission is judged on the same examples every time; locally it explores new
random examples on every run (and keeps failures in ``.hypothesis/``).
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
