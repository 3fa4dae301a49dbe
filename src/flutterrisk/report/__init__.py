"""Reports of the main job: a self-contained HTML page with its figures and tables."""

from flutterrisk.report.html import render_html, write_report

__all__ = ["render_html", "write_report"]
