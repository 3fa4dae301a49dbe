"""The README's Python API example (deck in, POF out) runs as written.

The block between ``<!-- api-example -->`` markers is executed from the repository root;
its printed numbers are checked against the tail's nominal flutter (README "composite
tail": 415.8 m/s, margin 1.50) and against [E9] for a normal ``X`` computed here by
SciPy quadrature (an independent route to the same integral).
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import warnings
from pathlib import Path

import pytest
from scipy import integrate, stats

#: runs the job (or the README's example) end to end
pytestmark = pytest.mark.e2e

ROOT = Path(__file__).resolve().parents[1]


def _snippet() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- api-example -->\s*```python\n(.*?)```\s*<!-- /api-example -->", text,
                  re.S)
    assert m, "README.md lost its api-example block"
    return m.group(1)


def test_readme_api_example(monkeypatch: pytest.MonkeyPatch) -> None:
    code = _snippet()
    assert len([ln for ln in code.splitlines() if ln.strip()]) <= 12  # "in ten lines"
    monkeypatch.chdir(ROOT)
    out = io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(out):
        warnings.simplefilter("ignore")
        exec(compile(code, "README.md:api-example", "exec"), {})
    m = re.fullmatch(r"V_f = ([\d.]+) m/s, margin ([\d.]+), POF ([\d.e+-]+)\n", out.getvalue())
    assert m, out.getvalue()
    vf, margin, pof = (float(g) for g in m.groups())
    assert vf == pytest.approx(415.8, abs=0.1) and margin == pytest.approx(vf / 277.0, abs=1e-3)
    # [E9] = E[1 - F_Va(m X)], F_Va Gumbel(1, 0.0063) [E7], X ~ N(1, 0.027): SciPy quad of
    # the log-integrand around its peak (the POF is ~1e-26, far below quad's absolute tol)
    m_ = vf / 277.0

    def logf(x: float) -> float:
        return float(stats.gumbel_r.logsf(m_ * x, 1.0, 0.0063) + stats.norm.logpdf(x, 1.0, 0.027))

    peak = max((logf(x), x) for x in [0.6 + 0.001 * i for i in range(400)])
    val, _ = integrate.quad(lambda x: math.exp(logf(x) - peak[0]), peak[1] - 0.1,
                            peak[1] + 0.1, points=[peak[1]], limit=200)
    ref = val * math.exp(peak[0])
    assert pof == pytest.approx(ref, rel=0.01)  # printed to 3 digits
