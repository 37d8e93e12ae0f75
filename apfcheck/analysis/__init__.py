"""Symbolic and certified analyses that claims build on (bounds, witness construction)."""
