"""Where batch work runs: this process, a local process pool, or a Ray cluster.

Batch jobs (sim labels, evaluation rounds) submit top-level functions with
picklable arguments and read the results back in submission order, so the
output never depends on the backend: every call is seeded by its arguments
alone, whichever process runs it.

Ray is an optional extra (``pip install 'grasplab[ray]'``), imported only when a
Ray address is given:

- ``auto`` or ``HOST:PORT`` connects to an existing cluster (``ray start --head``
  on the head node). The cluster's nodes need the same grasplab installed, and
  any scene given as a path must be readable at that path on every node.
- ``local`` starts a private Ray with ``workers`` CPUs for this run.
- If this process is already connected to Ray (``ray.init`` was called), that
  connection is used whatever the address, and left open.

Each call becomes one Ray task with one CPU (Ray's default), so a cluster runs as
many at once as it has CPUs.

Typical use::

    with Backend(workers=2) as backend:  # or Backend(ray_address="auto")
        handles = [backend.submit(run_round, config, r) for r in range(rounds)]
        results = [backend.result(h) for h in handles]
"""

from __future__ import annotations

import logging
import multiprocessing
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any

from core.errors import GraspLabError

logger = logging.getLogger(__name__)

RAY_LOCAL = "local"  # --ray value that starts a private local Ray for one run
RAY_INSTALL_HINT = "pip install 'grasplab[ray]'"


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise GraspLabError(f"--ray: Ray is not installed ({RAY_INSTALL_HINT}); use --workers N") from exc
    return ray


def connect_ray(address: str, workers: int = 1) -> tuple[Any, bool]:
    """Connect this process to Ray.

    Args:
        address: a cluster address (``HOST:PORT``), ``auto`` (the cluster this
            machine knows of: ``RAY_ADDRESS`` or the last ``ray start``), or ``local``.
        workers: CPUs of the private Ray that ``local`` starts.

    Returns:
        The ``ray`` module, and whether this call opened the connection (the
        caller then owns it and shuts it down).

    Raises:
        GraspLabError: Ray is not installed, or no cluster answers at ``address``.
    """
    ray = _import_ray()
    if ray.is_initialized():
        logger.info("Ray is already initialized in this process; using that connection")
        return ray, False
    try:
        if address == RAY_LOCAL:
            ray.init(num_cpus=workers, include_dashboard=False)
        else:
            ray.init(address=address)
    except ConnectionError as exc:
        raise GraspLabError(
            f"--ray {address}: no Ray cluster found ({exc}); start one with `ray start --head`, "
            f"pass its HOST:PORT, or use --ray {RAY_LOCAL} / --workers N"
        ) from exc
    return ray, True


class Backend:
    """Runs ``fn(*args)`` calls in-process (workers = 1), in a spawn pool, or on Ray.

    Args:
        workers: local worker processes (with Ray: the CPUs of ``local`` only).
        ray_address: a Ray cluster address, ``auto``, or ``local`` (start a local Ray
            with ``workers`` CPUs); None for no Ray.
    """

    def __init__(self, workers: int = 1, ray_address: str | None = None) -> None:
        if workers < 1:
            raise ValueError(f"workers: expected at least 1, got {workers}")
        if ray_address is not None and not ray_address.strip():
            raise ValueError("ray_address: expected a Ray address, 'auto' or 'local', got an empty string")
        self.workers = workers
        self.ray_address = ray_address
        self._pool: ProcessPoolExecutor | None = None
        self._ray: Any = None
        self._owns_ray = False
        self._remote: dict[Callable[..., Any], Any] = {}  # fn -> its Ray remote function
        if ray_address is not None:
            self._ray, self._owns_ray = connect_ray(ray_address, workers)
        elif workers > 1:
            self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

    @property
    def kind(self) -> str:
        """``ray``, ``pool`` or ``inline``: where submitted calls run."""
        if self._ray is not None:
            return "ray"
        return "pool" if self._pool is not None else "inline"

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Start ``fn(*args)``; return a handle for ``result``.

        ``fn`` must be a module-level function (workers import it by name).
        """
        if self._ray is not None:
            if fn not in self._remote:
                self._remote[fn] = self._ray.remote(fn)
            return self._remote[fn].remote(*args)
        if self._pool is not None:
            return self._pool.submit(fn, *args)
        return (fn, args)  # in-process: run lazily, in order, when the result is read

    def result(self, handle: Any, timeout: float | None = None) -> Any:
        """The value of a submitted call (waits for it, at most ``timeout`` seconds in a pool).

        Raises:
            TimeoutError: a pool call ran past ``timeout``; the pool's workers were
                stopped and replaced by fresh ones (calls in flight on them fail).
            Exception: whatever the call raised (for Ray, the task's original
                exception, with Ray's remote traceback as its cause).
        """
        if self._ray is not None:
            try:
                return self._ray.get(handle)
            except self._ray.exceptions.RayTaskError as exc:
                cause = getattr(exc, "cause", None)
                if isinstance(cause, Exception):
                    raise cause from exc
                raise
        if isinstance(handle, Future):
            try:
                return handle.result(timeout=timeout)
            except FutureTimeout:
                self._replace_pool()
                raise TimeoutError(f"a worker ran past {timeout:g} s; it was stopped and replaced") from None
        fn, args = handle
        return fn(*args)

    def _replace_pool(self) -> None:
        """Kill the pool's worker processes (a hung call holds one) and start a fresh pool."""
        pool = self._pool
        if pool is None:
            return
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))

    def close(self) -> None:
        """Stop the pool; disconnect from Ray if this backend connected (a cluster keeps running)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        if self._ray is not None:
            if self._owns_ray:
                self._ray.shutdown()
            self._ray = None
            self._owns_ray = False
            self._remote.clear()
