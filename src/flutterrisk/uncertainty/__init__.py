"""Structural uncertainty: random fields of composite properties, damage and repair."""

__all__: list[str] = []
