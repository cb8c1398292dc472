"""Evaluation: ``metrics`` computes every measure for every solver against a capture's ``gt/``."""
