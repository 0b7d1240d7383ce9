"""Typed results of a scene, each with a :class:`~dynelastica._status.Status` (layer 7; docs/results.md)."""
