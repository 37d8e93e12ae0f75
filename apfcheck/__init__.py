"""apfcheck: audit artificial-potential-field multi-robot controllers."""

__version__ = "0.1.0"
