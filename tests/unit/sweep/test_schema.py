"""The verdict sets of apfcheck.sweep.schema are the project's own (spelled out there to keep
the sweep readers import-light)."""

from apfcheck.claims.robustness import ROBUSTNESS_STATUSES
from apfcheck.claims.verdict import Status
from apfcheck.sweep import schema
from apfcheck.sweep.region import REGION_PARAMS


def test_verdict_sets_match_the_claims_and_the_region():
    verdicts = {s.value for s in Status}
    assert set(schema.CACHED_STATUSES) == (verdicts - {"ERROR"}) | {"NOT_APPLICABLE"}
    assert set(schema.TABLE_STATUSES) == verdicts | {"NOT_APPLICABLE", "INVALID"}
    assert schema.ROBUSTNESS_STATUSES == ROBUSTNESS_STATUSES
    assert schema._PAVING_PARAMS == REGION_PARAMS


def test_every_status_the_sweep_writes_passes_its_own_check():
    # What evaluate_point and the region write must never be refused by the readers.
    from apfcheck.sweep import mutations

    man, rows = mutations.base_sweep()
    schema.check_manifest(man, "sweep")
    schema.check_rows(rows, man, "thm1.convergence.status", "sweep")
    schema.check_paving(mutations.base_paving(), "paving")
