"""Virtual tests: Monte Carlo structural variants run through the flutter chain."""

__all__: list[str] = []
