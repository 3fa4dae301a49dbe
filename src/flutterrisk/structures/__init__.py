"""Structural models: typical section, beam wings, finite elements (``fe``)."""

__all__: list[str] = []
