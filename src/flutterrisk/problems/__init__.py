"""Problem builders: flutter problems assembled from the physics packages.

This layer sits above ``structures``, ``aero``, ``modal`` and ``flutter`` (see
"Architecture" in docs/DESIGN.md) and combines them into solvable cases:

- :mod:`~flutterrisk.problems.typical_section` — pitch-plunge(-flap) sections with
  Theodorsen aerodynamics as :class:`~flutterrisk.flutter.problem.FlutterProblem`
  (formerly ``flutterrisk.structures.typical_section``);
- :mod:`~flutterrisk.problems.strip` — Theodorsen strip theory on a
  :class:`~flutterrisk.structures.beam.BeamWing` (Goland wing; formerly
  ``flutterrisk.aero.strip``);
- :mod:`~flutterrisk.problems.nastran_reference` — NASTRAN's printed flutter
  summaries as a :class:`~flutterrisk.flutter.results.FlutterSolution` (formerly
  ``flutterrisk.io.f06.summaries_to_solution``);
- :mod:`~flutterrisk.problems.deck` — a NASTRAN SOL 145 deck in, its flutter summary
  out (FE modes, doublet lattice, splines; formerly ``flutterrisk.deck``);
- :mod:`~flutterrisk.problems.cases` — the built-in validation cases and their table
  (formerly ``flutterrisk.cases``).
"""

__all__: list[str] = []
