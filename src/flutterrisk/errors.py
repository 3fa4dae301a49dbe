"""Exception and warning types used throughout flutterrisk.

Every error raised for bad user input is an :class:`InputError` (a ``ValueError``)
whose message names the offending parameter, card, field and value.
"""

from __future__ import annotations

__all__ = [
    "ArtifactVersionWarning",
    "ConvergenceError",
    "DeckError",
    "DeckWarning",
    "FlutterRiskError",
    "InputError",
    "StoreError",
    "Terminated",
    "TrackingWarning",
    "UnsupportedCardError",
]


class FlutterRiskError(Exception):
    """Base class of all flutterrisk errors."""


class InputError(FlutterRiskError, ValueError):
    """Bad user input: the message names the parameter and the value."""


class DeckError(InputError):
    """A problem in a NASTRAN deck, naming the card, its id and the field.

    Parameters
    ----------
    message : str
        What is wrong.
    card : str, optional
        Card name, e.g. ``"PSHELL"``.
    card_id : int, optional
        The card's id (EID, PID, MID, ...).
    field : str, optional
        The field name or number, e.g. ``"T"`` or ``"field 4"``.
    """

    def __init__(
        self,
        message: str,
        card: str | None = None,
        card_id: int | None = None,
        field: str | None = None,
    ) -> None:
        self.card = card
        self.card_id = card_id
        self.field = field
        where = []
        if card:
            where.append(card if card_id is None else f"{card} {card_id}")
        if field:
            where.append(f"field {field}")
        prefix = f"{', '.join(where)}: " if where else ""
        super().__init__(prefix + message)


class UnsupportedCardError(DeckError):
    """Cards present in a deck that matter to the analysis but are not supported.

    Parameters
    ----------
    message : str
        What is not supported.
    card, card_id, field : optional
        As :class:`DeckError`.
    """


class ConvergenceError(FlutterRiskError, RuntimeError):
    """An iterative solution did not converge (the message says which and why)."""


class StoreError(FlutterRiskError):
    """A run store cannot be used (wrong deck/generator version, corrupt file)."""


class TrackingWarning(UserWarning):
    """Mode tracking was ambiguous (low MAC); the result may mix branches."""


class DeckWarning(UserWarning):
    """A deck runs but probably does not model what was meant (the message says why)."""


class Terminated(SystemExit):
    """The process got SIGTERM while running a batch of virtual tests.

    Raised in the main thread by the handler that :func:`flutterrisk.virtual_tests.runner.
    run_batch` installs, so that the workers are stopped and the finished runs written
    before the process ends. A :class:`SystemExit` with status 143 (128 + SIGTERM): not
    caught as an error, and a script that does not catch it exits as a shell expects
    after SIGTERM, without a traceback.

    Parameters
    ----------
    message : str
        What is printed.
    """

    def __init__(self, message: str = "SIGTERM") -> None:
        super().__init__(143)
        self.message = message

    def __str__(self) -> str:
        return self.message


class ArtifactVersionWarning(UserWarning):
    """A saved artifact was written by other library versions than this environment's.

    One line naming each package, the artifact's version and this environment's; the
    artifact still loads (a version change can move its predictions slightly).
    """
