"""Claims: the ``@claim`` declaration, verdicts, witnesses, collection and the runner.

A claim file (``proofs/claim_*.py``) declares checks like this; nothing runs at import time:

>>> from apfcheck.claims import Verdict, claim
>>> @claim(id="demo.identity", source="§0 eq. 0", statement="0 = 0", scenarios="any")
... def check_identity(ctx):
...     return Verdict.proved("both sides are the integer 0")
>>> check_identity.__apfcheck_claim__.statement
'0 = 0'
"""

from apfcheck.claims.collect import (
    BUILTIN_PACKAGE,
    CollectedClaim,
    builtin_claims_dir,
    collect_claims,
)
from apfcheck.claims.runner import (
    FAIL_ON,
    TRACKED_LIBRARIES,
    AuditResult,
    ClaimOutcome,
    ClaimResult,
    CorrectedResult,
    ProgressCallback,
    library_versions,
    run_claims,
)
from apfcheck.claims.spec import CLAIM_ATTRIBUTE, ClaimContext, ClaimSpec, claim, get_claim_spec
from apfcheck.claims.verdict import Corrected, Status, Verdict
from apfcheck.claims.witness import (
    WITNESS_KINDS,
    RecheckResult,
    Witness,
    get_rechecker,
    recheck_witness,
    register_rechecker,
    to_jsonable,
)

__all__ = [
    "BUILTIN_PACKAGE",
    "CLAIM_ATTRIBUTE",
    "FAIL_ON",
    "TRACKED_LIBRARIES",
    "WITNESS_KINDS",
    "AuditResult",
    "ClaimContext",
    "ClaimOutcome",
    "ClaimResult",
    "ClaimSpec",
    "CollectedClaim",
    "Corrected",
    "CorrectedResult",
    "ProgressCallback",
    "RecheckResult",
    "Status",
    "Verdict",
    "Witness",
    "builtin_claims_dir",
    "claim",
    "collect_claims",
    "get_claim_spec",
    "get_rechecker",
    "library_versions",
    "recheck_witness",
    "register_rechecker",
    "run_claims",
    "to_jsonable",
]
