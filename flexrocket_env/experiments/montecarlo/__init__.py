"""Monte Carlo dispersion campaigns: N seeded flights, local or on a Dask cluster.

A campaign (:class:`Campaign`) flies ``runs`` episodes of ``FlexRocket-v0`` with one
controller.  Run ``i`` draws its env seed and parameters from
``SeedSequence(seed).spawn(runs)[i]`` (:mod:`.spec`), so a run depends on nothing but the
campaign seed and its id: not on the batch it is flown in, the backend, the number of workers
or the order batches finish; :func:`replay` flies it alone.

- :mod:`.spec`: dispersion definitions (YAML), the campaign, the per-run draws;
- :mod:`.runner`: one batch on the native vector env (:func:`agents.rollout.rollout`), the
  local process pool and Dask, :func:`run_campaign`;
- :mod:`.store`: Parquet parts, their manifest (row counts, sha256, the config hash), the
  folder lock, resume checks, :func:`read_results`;
- :mod:`.statistics`: :func:`summarize` (Wilson interval, loads, correlations);
- :mod:`.plots`: the summary's figures; :mod:`.replay`: one run alone.

Needs the ``mc`` extra (``pip install 'flexrocket[mc]'``: pyarrow; dask[distributed] for the
``dask`` backend); plots need the ``plot`` extra.
"""

from .errors import MonteCarloError
from .replay import replay
from .runner import fly_batch, resolve, run_campaign
from .spec import (
    Campaign,
    DispersionSpec,
    Distribution,
    campaign_fields,
    load_dispersion,
    parse_distribution,
    run_parameters,
    run_seed_sequence,
)
from .statistics import summarize, wilson_interval
from .store import (
    StoreCheck,
    campaign_lock,
    check_store,
    config_hash,
    done_batches,
    load_manifest,
    read_results,
)

__all__ = [
    "Campaign",
    "DispersionSpec",
    "Distribution",
    "MonteCarloError",
    "StoreCheck",
    "campaign_fields",
    "campaign_lock",
    "check_store",
    "config_hash",
    "done_batches",
    "fly_batch",
    "load_dispersion",
    "load_manifest",
    "parse_distribution",
    "read_results",
    "replay",
    "resolve",
    "run_campaign",
    "run_parameters",
    "run_seed_sequence",
    "summarize",
    "wilson_interval",
]
