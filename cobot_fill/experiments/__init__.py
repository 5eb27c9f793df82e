"""Reproducible experiments of the paper, shared by ``tools/`` (the full runs) and the tests (small seed
sets)."""
