"""Hypothesis profiles: random exploration locally, a fixed derandomized search on CI."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
