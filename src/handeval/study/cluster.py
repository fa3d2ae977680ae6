"""Start a Dask cluster on SLURM or PBS with dask-jobqueue, from a TOML file.

The file (``--cluster slurm.toml``; ``examples/slurm.toml`` is a template)::

    scheduler = "slurm"      # "slurm" or "pbs": the batch system
    jobs = 4                 # batch jobs to start (each runs `processes` Dask workers)
    # or, instead of `jobs`, let Dask add and remove jobs with the load:
    # [adapt]
    # minimum_jobs = 1
    # maximum_jobs = 20

    [job]                    # passed as keywords to dask_jobqueue.SLURMCluster / PBSCluster
    queue = "compute"
    account = "my-project"
    cores = 32               # cores per job
    processes = 32           # worker processes per job: one core, one thread each
    memory = "64GB"          # per job
    walltime = "02:00:00"
    job_script_prologue = ["source $HOME/venvs/handeval/bin/activate"]

Every key of ``[job]`` is checked against the keywords dask-jobqueue accepts:
a typo is an error, not silently ignored. The scheduler runs in the process
that runs ``handeval`` (a login node, or a job of its own); the workers run in
the batch jobs and need handeval installed (the prologue) and a route back to
the scheduler.
"""

from __future__ import annotations

import inspect
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from handeval.design.errors import DesignError

SCHEDULERS = ("slurm", "pbs")
_TOP_KEYS = {"scheduler", "jobs", "adapt", "job"}
_ADAPT_KEYS = {"minimum_jobs", "maximum_jobs"}


@dataclass(frozen=True)
class ClusterConfig:
    """A parsed cluster file.

    Attributes
    ----------
    scheduler : {"slurm", "pbs"}
    jobs : int or None
        Fixed number of batch jobs.
    adapt : dict or None
        ``minimum_jobs`` / ``maximum_jobs`` for adaptive scaling.
    job : dict
        Keywords for the dask-jobqueue cluster class.
    """

    scheduler: str
    jobs: int | None = None
    adapt: dict[str, int] | None = None
    job: dict[str, Any] = field(default_factory=dict)


def _cluster_class(scheduler: str) -> Any:
    import dask_jobqueue

    return dask_jobqueue.SLURMCluster if scheduler == "slurm" else dask_jobqueue.PBSCluster


def _accepted_keywords(scheduler: str) -> set[str]:
    import dask_jobqueue.core
    import dask_jobqueue.pbs
    import dask_jobqueue.slurm

    job_class = dask_jobqueue.slurm.SLURMJob if scheduler == "slurm" else dask_jobqueue.pbs.PBSJob
    names: set[str] = set()
    for function in (job_class.__init__, dask_jobqueue.core.Job.__init__, dask_jobqueue.core.JobQueueCluster.__init__):
        names.update(
            p.name for p in inspect.signature(function).parameters.values() if p.kind is p.POSITIONAL_OR_KEYWORD
        )
    return names - {"self", "scheduler", "job_cls", "loop", "asynchronous", "config_name", "n_workers"}


def parse_cluster_config(data: dict[str, Any], where: str = "cluster") -> ClusterConfig:
    """Check a cluster file's table and return its :class:`ClusterConfig`."""
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise DesignError(f"{where}.{unknown[0]}", data[unknown[0]], f"one of {', '.join(sorted(_TOP_KEYS))}")
    scheduler = data.get("scheduler")
    if scheduler not in SCHEDULERS:
        raise DesignError(f"{where}.scheduler", scheduler, f"one of {', '.join(SCHEDULERS)}")
    jobs = data.get("jobs")
    adapt = data.get("adapt")
    if jobs is not None and adapt is not None:
        raise DesignError(f"{where}.jobs", jobs, "either jobs or [adapt], not both")
    if jobs is None and adapt is None:
        raise DesignError(f"{where}.jobs", None, "a number of batch jobs (or an [adapt] table)")
    if jobs is not None and not (isinstance(jobs, int) and not isinstance(jobs, bool) and jobs >= 1):
        raise DesignError(f"{where}.jobs", jobs, "a positive number of batch jobs")
    if adapt is not None:
        if not isinstance(adapt, dict) or set(adapt) - _ADAPT_KEYS or not adapt:
            raise DesignError(f"{where}.adapt", adapt, "a table with minimum_jobs and/or maximum_jobs")
        for key, value in adapt.items():
            if not (isinstance(value, int) and value >= 0):
                raise DesignError(f"{where}.adapt.{key}", value, "a non-negative number of jobs")
    job = data.get("job", {})
    if not isinstance(job, dict):
        raise DesignError(f"{where}.job", job, "a table of dask-jobqueue keywords")
    accepted = _accepted_keywords(scheduler)
    for key in sorted(job):
        if key not in accepted:
            raise DesignError(f"{where}.job.{key}", job[key], f"a dask-jobqueue {scheduler} keyword (see docs/studies.md)")
    return ClusterConfig(scheduler=scheduler, jobs=jobs, adapt=adapt, job=dict(job))


def read_cluster_config(path: str | os.PathLike[str]) -> ClusterConfig:
    """Read and check a cluster TOML file."""
    from handeval.design.toml_format import read_toml_file

    path = Path(path)
    return parse_cluster_config(read_toml_file(path, "cluster"), where=path.name)


def load_cluster(path: str | os.PathLike[str], *, scale: bool = True) -> Any:
    """Start the dask-jobqueue cluster that the file at ``path`` describes.

    With ``scale=False`` no batch job is submitted (to inspect
    ``cluster.job_script()``).
    """
    config = read_cluster_config(path)
    cluster = _cluster_class(config.scheduler)(**config.job)
    if scale:
        if config.jobs is not None:
            cluster.scale(jobs=config.jobs)
        else:
            cluster.adapt(**(config.adapt or {}))
    return cluster
