"""Claims: the ``@claim`` declaration, verdicts, witnesses, collection and the runner.

A claim file (``proofs/claim_*.py``) declares checks like this; nothing runs at import time.
``needs`` says what a scenario must contain for the claim to apply (here: some fire); on any
other scenario the claim is recorded as not applicable, with the missing need:

>>> from apfcheck.claims import Verdict, claim
>>> @claim(id="demo.identity", source="§0 eq. 0", statement="0 = 0", needs=("fires",))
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
    NotApplicable,
    ProgressCallback,
    library_versions,
    run_claims,
)
from apfcheck.claims.spec import (
    CLAIM_ATTRIBUTE,
    ClaimContext,
    ClaimSpec,
    claim,
    get_claim_spec,
    need_tokens,
    unmet_needs,
)
from apfcheck.claims.verdict import Corrected, PremiseFails, Status, Verdict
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
    "NotApplicable",
    "PremiseFails",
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
    "need_tokens",
    "recheck_witness",
    "register_rechecker",
    "run_claims",
    "to_jsonable",
    "unmet_needs",
]
