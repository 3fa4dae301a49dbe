"""The HTML report: self-contained, escaped, every figure embedded; renders in Chromium.

The fast tests render a small :class:`~flutterrisk.job.JobResult`: the summary of the
tiny job (``summary_tiny.json``, written by ``flutterrisk run tests/job/tiny_job.toml``)
with small PNGs drawn here. The browser test opens the report in headless Chromium
(Debian's ``chromium`` package; ``make test`` installs it when it can), takes a
screenshot and dumps the DOM after the page's script has counted the decoded figures
(``naturalWidth > 0``); it is skipped, with the reason, where chromium is absent.
"""

from __future__ import annotations

import base64
import copy
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.job import Figure, JobResult
from flutterrisk.report import render_html, write_report

SUMMARY = Path(__file__).with_name("summary_tiny.json")
SECTIONS = ("model", "virtual_tests", "surrogate", "fleet", "diagnostics", "life", "margins")


def _png(path: Path, seed: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot(np.random.default_rng(seed).normal(size=20))
    fig.savefig(path, dpi=50)
    plt.close(fig)


def _result(tmp_path: Path, drop: tuple[str, ...] = ()) -> JobResult:
    summary = json.loads(SUMMARY.read_text())
    summary.pop("figures", None)
    for k in drop:
        summary.pop(k)
    figs = []
    for i, sec in enumerate(s for s in SECTIONS if s in summary or
                            (s == "diagnostics" and "fleet" in summary)):
        name = f"fig_{sec}.png"
        _png(tmp_path / name, i)
        figs.append(Figure(name, f"figure <{sec}>", f"caption of {sec} & more", sec))
    return JobResult(summary, figs, tmp_path)


def test_report_embeds_every_figure_and_escapes(tmp_path: Path) -> None:
    res = _result(tmp_path)
    html = write_report(res).read_text()
    blobs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(blobs) == len(res.figures) == 7
    for blob, f in zip(blobs, res.figures):
        assert base64.b64decode(blob) == (tmp_path / f.file).read_bytes()
    assert "tiny &lt;job&gt; &amp; test" in html and "<job>" not in html  # config name
    assert "figure &lt;fleet&gt;" in html and "caption of fleet &amp; more" in html
    assert f'data-images-total="{len(res.figures)}"' in html
    assert not re.search(r'(src|href)="(https?:|//|file:)', html)  # nothing external
    for sec in SECTIONS:
        assert f'id="{sec}"' in html
    s = res.summary
    # numbers of the summary appear as written (format of the tables)
    assert f"{s['model']['design_margin']:.4f}" in html
    assert s["model"]["deck_sha256"] in html
    assert f"{s['fleet']['bayes']['posterior']['pof_flaps_retracted']['mean']:.3e}" in html


def test_report_without_the_optional_stages(tmp_path: Path) -> None:
    res = _result(tmp_path, drop=("surrogate", "fleet", "life", "margins"))
    html = render_html(res.summary, [{"data": "", "title": f.title, "caption": f.caption,
                                      "section": f.section} for f in res.figures])
    assert 'id="model"' in html and 'id="fleet"' not in html and 'id="diagnostics"' not in html


def test_missing_figure_is_an_input_error(tmp_path: Path) -> None:
    res = _result(tmp_path)
    (tmp_path / res.figures[2].file).unlink()
    with pytest.raises(InputError, match=r"figure .*fig_surrogate\.png.* is missing"):
        write_report(res)


def test_surrogate_of_another_store_is_flagged(tmp_path: Path) -> None:
    res = _result(tmp_path)
    s = copy.deepcopy(res.summary)
    assert "trained on this run store" in render_html(s, [])
    s["surrogate"]["trained_on_this_store"] = False
    html = render_html(s, [])
    assert "trained on another run store" in html and "all held out" not in html
    # with the job store's own held-out metrics (the demo: the shipped surrogates/tail2)
    sm = copy.deepcopy(s["surrogate"]["card_metrics"])
    sm.update(n=300, q2_all=0.97017)
    s["surrogate"]["store_metrics"] = sm
    html = render_html(s, [])
    assert "store (300 runs, all held out)" in html and "0.97017" in html


def test_unconverged_chain_is_flagged(tmp_path: Path) -> None:
    res = _result(tmp_path)
    s = copy.deepcopy(res.summary)
    s["fleet"]["bayes"]["diagnostics"]["passed"] = False
    html = render_html(s, [])
    assert "NOT converged" in html
    s["fleet"]["bayes"]["diagnostics"]["passed"] = True
    assert "NOT converged" not in render_html(s, [])


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _chromium(*args: str) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                           "--hide-scrollbars", "--allow-file-access-from-files", *args],
                          capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (Debian package "
                    "'chromium'; `make test` installs it when it can)")
def test_report_renders_in_headless_chromium(tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    res = _result(tmp_path)
    report = write_report(res)
    shot = tmp_path / "shot.png"
    r = _chromium("--window-size=1200,2400", f"--screenshot={shot}", report.as_uri())
    assert shot.is_file(), r.stderr[-2000:]
    img = mpimg.imread(shot)
    assert img.shape[:2] == (2400, 1200)
    assert float(np.std(img[..., :3])) > 0.05  # not a blank page
    r = _chromium("--virtual-time-budget=10000", "--dump-dom", report.as_uri())
    dom = r.stdout
    assert "<h1>tiny &lt;job&gt; &amp; test</h1>" in dom, r.stderr[-2000:]
    n = len(res.figures)
    assert len(re.findall(r"<img ", dom)) == n
    ok = re.search(r'data-images-ok="(\w+)"', dom)
    assert ok is not None and ok.group(1) == str(n), (ok and ok.group(1), n)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")
def test_chromium_check_sees_a_broken_figure(tmp_path: Path) -> None:
    """The DOM check can fail: a corrupt PNG is counted as not decoded."""
    res = _result(tmp_path)
    (tmp_path / res.figures[0].file).write_bytes(b"\x89PNG\r\n\x1a\n not a png")
    report = write_report(res)
    dom = _chromium("--virtual-time-budget=10000", "--dump-dom", report.as_uri()).stdout
    ok = re.search(r'data-images-ok="(\w+)"', dom)
    assert ok is not None and ok.group(1) == str(len(res.figures) - 1)


def test_design_point_leads_and_the_decks_crossing_is_a_detail(tmp_path: Path) -> None:
    s = copy.deepcopy(_result(tmp_path).summary)
    assert "design point (nominal design)" not in render_html(s, [])  # a p-k deck: none
    s["model"]["design_point"] = {
        "velocity": 360.926, "frequency_hz": 27.9355, "mechanism": "mode 5 + mode 4",
        "mechanism_class": "torsion_rudder", "margin": 1.94885, "v_dive": 185.2,
        "mach": 0.89, "soft": False, "method": "matched point M 0.89"}
    html = render_html(s, [])
    assert "design point (nominal design)" in html and "1.9488" in html
    assert html.index("design point (nominal design)") < html.index("own lowest crossing")


def test_report_marks_unresolved_margins_pofs(tmp_path: Path) -> None:
    """Issue 25 sec. 4: a margins POF marked not resolved is printed as such, never as its
    number; an active-learning value is labelled; the design margin for a target POF is
    shown with its interval, or as not resolved."""
    from flutterrisk.bayes.margins import POF_COLUMNS

    res = _result(tmp_path)
    m = res.summary["margins"]
    rows = []
    for margin, hidden in ((1.15, None), (1.4, "pof_life_damaged")):
        r = {"margin": margin, "y_prior": [0.9, 0.09], "pof_life_damaged_se": 1e-5}
        for k in POF_COLUMNS:
            r[k] = 7.777e-9 if k == hidden else 2.5e-3
            if k.startswith("pof_fleet_") and k != "pof_fleet_prior_quadrature":
                r[k + "_band"] = [6.666e-9, 8.888e-9] if k == hidden else [1e-3, 4e-3]
        r["resolution"] = {k: {"status": "covered", "u_share_below": 0.01} for k in POF_COLUMNS}
        r["reported"] = {k: r[k] for k in POF_COLUMNS}
        if hidden:
            r["resolution"][hidden] = {"status": "not_resolved", "u_share_below": 0.4,
                                       "reason": "0.4 of it from U the validation does not "
                                                 "cover (more than 0.1)"}
            r["reported"][hidden] = None
        rows.append(r)
    al = {"pof": 1.23e-6, "cov": 0.08, "n_calls": 140, "n_subspace_solves": 9,
          "method": "ak-is-subspace", "resolved": True, "why": "", "quantity": "[E9] test"}
    rows[0]["resolution"]["pof_e9_y1"] = {"status": "active_learning", "u_share_below": 1.0,
                                          "active_learning": al}
    rows[0]["reported"]["pof_e9_y1"] = 1.23e-6
    m.update(rows=rows, x_population="surrogate",
             coverage={"u_cut": 0.95, "k": 5, "n_runs": 300, "max_share": 0.1,
                       "source": "the job's 300 runs", "criterion": "a POF is covered when"},
             not_resolved=[{"margin": 1.4, "column": "pof_life_damaged"}],
             active_learning={"enabled": True, "budget": 500, "solves": 140, "points": 1,
                              "skipped_margins": []},
             design_margin_for_target={"found": True, "margin": 2.3829,
                                       "margin_ci": [2.3281, 2.4376], "target_pof": 1e-7,
                                       "of": "life_damaged", "status": "not_resolved",
                                       "reason": "Monte Carlo relative SE above 0.1",
                                       "method": "bisection"})
    html = render_html(res.summary, [])
    sec = html[html.index('<h2 id="margins">'):html.index('<h2 id="provenance">')]
    assert "7.777e-09" not in sec and "6.666e-09" not in sec  # neither value nor band
    assert sec.count(">not resolved</span>") == 1
    assert "1.230e-06<sup>AL</sup>" in sec and "140 flutter solves" in sec
    assert "(9 for the subspace)" in sec and "active learning in the gradient subspace" in sec
    assert "<b>2.3829</b>" in sec and "2.3281 .. 2.4376" in sec
    assert "not resolved: Monte Carlo relative SE above 0.1" in sec
    # the lines (margins.active_method = "lines", the default): their design points'
    # solves, the method's name
    al.update(method="line sampling on the direct chain along FORM design points",
              n_design_solves=44)
    del al["n_subspace_solves"]
    m["active_learning"]["method"] = "lines"
    html = render_html(res.summary, [])
    sec = html[html.index('<h2 id="margins">'):html.index('<h2 id="provenance">')]
    assert "(44 for the design points)" in sec and "design points and line sampling" in sec
