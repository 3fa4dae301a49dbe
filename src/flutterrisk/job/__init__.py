"""The main job of flutterrisk (``flutterrisk run CONFIG.toml``): deck in, POF out.

:func:`run_job` runs every stage (nominal flutter, virtual tests, surrogate, fleet POF with
flight tests, service life with damage and inspections, POF versus margin) on a
validated config (:mod:`flutterrisk.job.config`); :func:`flutterrisk.report.write_report`
turns its :class:`JobResult` into the HTML report.
"""

from flutterrisk.job.config import SCHEMA, JobConfig, load_config, schema_text, validate_config
from flutterrisk.job.run import STAGES, Figure, JobResult, headline, run_job, stage_seed

__all__ = ["SCHEMA", "STAGES", "Figure", "JobConfig", "JobResult", "headline", "load_config",
           "run_job", "schema_text", "stage_seed", "validate_config"]
