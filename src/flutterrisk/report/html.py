"""The job's report: one self-contained HTML file (figures embedded as base64 PNG).

:func:`write_report` renders a :class:`~flutterrisk.job.run.JobResult` (its JSON summary
and figure list) with a Jinja2 template (autoescaped: every string from a deck or a
config is escaped) into ``report.html`` next to the PNGs and ``summary.json``. The page
needs nothing else: no network, no external file. A small script marks the ``<body>``
with ``data-images-ok`` / ``data-images-total`` once every figure has decoded
(``naturalWidth > 0``), which the headless-browser test reads from the DOM.
"""

from __future__ import annotations

import base64
import math
from pathlib import Path
from typing import Any

from flutterrisk.errors import InputError

__all__ = ["render_html", "write_report"]

SECTIONS = (
    ("model", "Model and nominal flutter"),
    ("virtual_tests", "Virtual tests"),
    ("surrogate", "Surrogate"),
    ("fleet", "Fleet POF with flight tests"),
    ("diagnostics", "Bayesian diagnostics"),
    ("tested_aircraft", "Tested aircraft: ground-vibration test"),
    ("life", "Service life: damage, inspections, repair"),
    ("margins", "POF versus design margin"),
)

#: the Jinja2 template, shipped as package data next to this module
TEMPLATE = "report.html.j2"


def _g(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.5g}" if isinstance(x, float) else str(x)


def _e(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{float(x):.3e}"


def render_html(summary: dict[str, Any], figures: list[dict[str, str]]) -> str:
    """The report's HTML from a job summary and its figures.

    Parameters
    ----------
    summary : dict
        :attr:`flutterrisk.job.JobResult.summary` (or ``summary.json`` read back).
    figures : list of dict
        ``{"data": base64 PNG, "title", "caption", "section"}`` per figure.

    Returns
    -------
    str
        The HTML document (figures embedded).
    """
    import json
    from importlib import resources

    from jinja2 import Environment, StrictUndefined

    env = Environment(autoescape=True, undefined=StrictUndefined, trim_blocks=False)
    text = resources.files("flutterrisk.report").joinpath(TEMPLATE).read_text(encoding="utf-8")
    tpl = env.from_string(text)
    present = {k for k, _ in SECTIONS if k in summary} | (
        {"diagnostics"} if "fleet" in summary else set())

    class _Attr(dict):  # the template reads s.fleet etc.; missing sections are falsy
        def __getattr__(self, k: str) -> Any:
            v = self.get(k)
            return _Attr(v) if isinstance(v, dict) else v

    s = _Attr(summary)
    prov = s.provenance
    return tpl.render(s=s, prov=prov, figures=figures, n_figures=len(figures),
                      sections=SECTIONS, present=present, g=_g, e=_e,
                      config_text=json.dumps(summary["provenance"].get("config", {}),
                                             indent=2))


def write_report(result: Any, out_dir: str | Path | None = None) -> Path:
    """Write ``report.html`` (self-contained) for a :class:`~flutterrisk.job.JobResult`.

    Parameters
    ----------
    result : JobResult
        With ``summary``, ``figures`` (PNG files relative to ``out_dir``) and ``out_dir``.
    out_dir : path, optional
        Folder of the PNGs and of the report (default ``result.out_dir``).

    Returns
    -------
    Path
        The report file.

    Raises
    ------
    InputError
        A figure file is missing.
    """
    out = Path(out_dir if out_dir is not None else result.out_dir)
    figs = []
    for f in result.figures:
        p = out / f.file
        if not p.is_file():
            raise InputError(f"report: figure {str(p)!r} is missing")
        figs.append({"data": base64.b64encode(p.read_bytes()).decode("ascii"),
                     "title": f.title, "caption": f.caption, "section": f.section})
    html = render_html(result.summary, figs)
    target = out / "report.html"
    tmp = target.with_suffix(".html.tmp")
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(target)
    return target
