"""YAML configs: typed schema and loading with positioned errors."""

from texbake.config.loader import LoadedJob, load_job
from texbake.config.schema import Job

__all__ = ["Job", "LoadedJob", "load_job"]
