"""The engine of Monte Carlo campaigns: chunks of runs on Dask workers.

One engine for one machine and for many: `engine(workers=K)` starts a `LocalCluster`
of K single-threaded worker processes (one per core by default), and
`engine(scheduler="tcp://HOST:8786")` joins a cluster started with `dask scheduler` and
`dask worker tcp://HOST:8786` on any number of hosts; the code that flies the runs is
the same.

- What a worker holds: a `CampaignPlugin` (a Dask `WorkerPlugin`, sent to every worker,
  and to any worker that joins later) carries the campaign (the scenario, the mode, the
  guidance period) and loads the compiled kernels in its `setup`, once per worker, from
  that host's own kernel cache (`simnode.sources.kernel_cache_dir`: beside the installed
  package, so each host keeps its own) or compiles them there. A task is the plugin's
  name and its chunk's dispersions (`pack`: six numbers a run), whatever the scenario.
- The draws are the client's: `montecarlo.draw(n, seed)`, run i's dispersion from the
  seed and i only, so the rows are the same for any worker count and chunk size.
- Workers return rows, a chunk's as one table; the client writes them (`execute`'s
  `on_part`). A worker never
  needs the campaign's directory.
- A worker that dies (killed, its host lost) takes its running task with it; the
  scheduler gives that task to another worker, and its rows arrive once, from the
  future the client holds for it.
- A worker with other physics than the client (another version of the package on a
  host) refuses the campaign's tasks: the client stops with one line saying so.

A script that starts a LocalCluster (`engine(workers=K)`) does it under
`if __name__ == "__main__":`: the worker processes are spawned, and each imports the
script's main module again.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import re
import signal
import time
import uuid
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
from distributed import Client, LocalCluster, WorkerPlugin, as_completed, get_worker

from reentry import montecarlo as mc
from reentry import openloop, runstore
from reentry.warm import warm
from simnode.sources import sources_digest

ADDRESS = re.compile(r"(tcp|tls)://[^\s/:]+(:\d+)?")  # a scheduler's address
CONNECT_TIMEOUT_S = 4.0  # a scheduler that has not answered by then is not there
WORKER_WAIT_S = 60.0  # a cluster without a worker after this long says so
# the default chunk: a closed-loop run takes one to several seconds (the glider at
# 10 Hz ~3 s, the capsule ~1.5 s), two make a task of a few seconds; an open-loop
# trajectory at the guidance step takes about a millisecond
CHUNK_CLOSED_LOOP = 2
CHUNK_OPEN_LOOP = 5000


class EngineError(Exception):
    """The cluster cannot be reached or cannot fly the campaign (one line)."""


@dataclass(frozen=True)
class Campaign:
    """What every run of a campaign shares: the scenario (its guidance view: the nominal
    world; each run's world is `montecarlo.truth_scenario`), the mode (a guidance mode of
    `montecarlo.MODES`, or `openloop.MODE`) and the guidance period."""

    scenario: object
    mode: str
    guidance_period_s: float

    @property
    def open_loop(self) -> bool:
        return self.mode == openloop.MODE


def default_chunk(campaign: Campaign) -> int:
    return CHUNK_OPEN_LOOP if campaign.open_loop else CHUNK_CLOSED_LOOP


class CampaignPlugin(WorkerPlugin):
    """The campaign on a worker, its kernels loaded once (`setup`)."""

    def __init__(self, campaign: Campaign):
        self.campaign = campaign
        self.physics = sources_digest()
        self.name = f"reentry-campaign-{uuid.uuid4().hex[:12]}"
        self.refusal: str | None = None
        self.setup_s = math.nan

    def setup(self, worker) -> None:
        t0 = time.perf_counter()
        here = sources_digest()
        if here != self.physics:
            self.refusal = (
                f"worker {worker.address} has physics {here}, the campaign {self.physics}: "
                "install the same reentry on every host"
            )
            return
        warm(self.campaign.scenario)
        self.setup_s = time.perf_counter() - t0


def pack(dispersions) -> np.ndarray:
    """A chunk's dispersions as one (n, 6) array, the run index first: Dask looks
    through a task's arguments for futures and collections, object by object (2.3 s for
    40,000 dataclasses here), and not into an array. The floats go through unchanged."""
    return np.array(
        [
            (
                d.run,
                d.density_factor,
                d.fpa_delta_deg,
                d.alpha_bias_deg,
                d.wind_mps,
                d.wind_from_deg,
            )
            for d in dispersions
        ],
        float,
    ).reshape(-1, 6)


def unpack(a: np.ndarray) -> list:
    """The dispersions of `pack`'s array."""
    return [mc.Dispersion(int(r[0]), *(float(x) for x in r[1:])) for r in a.tolist()]


def fly_chunk(plugin_name: str, packed: np.ndarray) -> pa.Table:
    """A task: the rows of one chunk's runs (`pack`), flown on this worker, as one table
    (`runstore.SCHEMA`: a few hundred bytes a run on the wire, and the client writes it
    as it comes)."""
    dispersions = unpack(packed)
    plugin = get_worker().plugins[plugin_name]
    if plugin.refusal:
        raise EngineError(plugin.refusal)
    c = plugin.campaign
    if c.open_loop:
        return openloop.fly_table(c.scenario, dispersions)
    return runstore.table(
        [mc.fly(c.scenario, d, c.guidance_period_s, mode=c.mode) for d in dispersions]
    )


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while worker processes start: they inherit it, so a Ctrl-C at
    the terminal (which signals the whole foreground group) reaches the client alone,
    which stops them in order."""
    try:
        before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: nothing to hand on
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)


def has_dashboard() -> bool:
    """The dashboard needs bokeh (the `dashboard` extra)."""
    return importlib.util.find_spec("bokeh") is not None


@contextlib.contextmanager
def engine(workers: int | None = None, scheduler: str | None = None):
    """A Dask client: of a running cluster (`scheduler`, tcp://HOST:PORT), or of a
    LocalCluster of `workers` single-threaded processes. EngineError when the scheduler
    does not answer within CONNECT_TIMEOUT_S."""
    cluster = None
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    if scheduler is not None:
        if not ADDRESS.fullmatch(scheduler):
            raise EngineError(
                f"--scheduler {scheduler}: expected tcp://HOST:PORT (or tls://HOST:PORT), "
                "the address `dask scheduler` prints"
            )
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as e:
            detail = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise EngineError(
                f"--scheduler {scheduler}: no Dask scheduler answered within "
                f"{CONNECT_TIMEOUT_S:g} s ({detail})"
            ) from None
    else:
        with _sigint_ignored():
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: another cluster may hold 8787
                # a worker whose heartbeat meets a scheduler already closed logs an
                # ERROR with a traceback at every shutdown under load: the engine says
                # what went wrong itself (a task's failure, a lost cluster), in one line
                silence_logs=logging.CRITICAL,
            )
        client = Client(cluster, set_as_default=False)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def chunks(dispersions: list, size: int) -> list[tuple]:
    """The dispersions in chunks of `size` runs, in run order."""
    return [tuple(dispersions[i : i + size]) for i in range(0, len(dispersions), size)]


def execute(client, campaign: Campaign, dispersions: list, chunk: int, on_part) -> int:
    """Fly the runs of `dispersions` on the client's cluster, `chunk` runs a task; call
    on_part(table) with each finished chunk's rows (`fly_chunk`), in the order they
    finish. Returns the number of runs flown. EngineError when no worker joins within
    WORKER_WAIT_S or a task fails."""
    if not dispersions:
        return 0
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except TimeoutError:
        raise EngineError(
            f"the cluster at {client.scheduler.address} has no worker after "
            f"{WORKER_WAIT_S:g} s: start one with `dask worker {client.scheduler.address}`"
        ) from None
    plugin = CampaignPlugin(campaign)
    client.register_plugin(plugin)
    parts = chunks(dispersions, chunk)
    token = plugin.name.rsplit("-", 1)[1]
    keys = [f"montecarlo-runs-{p[0].run}-{p[-1].run}-{token}" for p in parts]
    packed = [pack(p) for p in parts]
    futures = client.map(fly_chunk, [plugin.name] * len(parts), packed, key=keys)
    flown = 0
    try:
        for f in as_completed(futures, loop=client.loop):
            try:
                part = f.result()
            except EngineError:
                raise
            except Exception as e:  # noqa: BLE001
                raise EngineError(f"task {f.key} failed on the cluster: {e!r}") from None
            f.release()
            flown += len(part)
            on_part(part)
    finally:
        client.cancel([f for f in futures if not f.done()])
        # a long-lived cluster keeps no campaign's scenario after the campaign
        with contextlib.suppress(Exception):
            client.unregister_worker_plugin(plugin.name)
    return flown
