"""The paper's claims as code, one file per section; shipped as ``apfcheck.proofs``."""
