"""File formats: NASTRAN bulk data (through pyNastran), OP4 matrices, f06 results."""

__all__: list[str] = []
