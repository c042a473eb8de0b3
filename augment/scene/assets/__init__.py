"""Procedural appearance generators: take the rig, the identity and an explicit rng, return plain data."""
