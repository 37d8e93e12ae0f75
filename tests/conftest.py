"""Shared test configuration: the Hypothesis profiles of :mod:`apfcheck.settings`.

``HYPOTHESIS_PROFILE`` picks ``quick``, ``ci`` (the default, derandomised) or ``deep``, so a
local run and CI draw the same examples unless asked otherwise.
"""

import os

from hypothesis import settings

from apfcheck.settings import register_hypothesis_profiles

register_hypothesis_profiles()
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
