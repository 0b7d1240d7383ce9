"""Scenes: the schema of a scene file, its parsing and validation, and the runs it asks for (layers 6 and 8; docs/scenes.md).

This package initialiser imports nothing: the results layer imports ``schema`` alone.
"""
