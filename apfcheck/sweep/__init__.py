"""Parameter sweeps on Dask and certified parameter regions.

``apfcheck sweep`` runs claims and measures at every point of a grid or sample of scenario
keys (:mod:`apfcheck.sweep.run`, tasks on ``dask.distributed``); :mod:`apfcheck.sweep.region`
certifies boxes of potential parameters with interval arithmetic. What the readers of sweep
folders, caches and pavings accept is in :mod:`apfcheck.sweep.schema`, their limits in
:mod:`apfcheck.sweep.limits`.
"""

from apfcheck.sweep.params import (
    ParamRange,
    Sample,
    apply_overrides,
    parse_param,
    parse_sample,
    point_scenario,
    sample_points,
)

__all__ = ["ParamRange", "Sample", "apply_overrides", "parse_param", "parse_sample",
           "point_scenario", "sample_points"]
