"""Packaged data files (twin.yaml; example discrepancy scenarios in scenarios/)."""
