"""Large single renders split into row bands, run here, in worker processes or
on a Dask cluster.

A band is rendered by itself, bit for bit as the whole film renders its rows: its samples carry
their index in the whole film (the sampler's seed, the pixel, the camera's film coordinate and the
order in which a pixel's samples are summed are the untiled render's;
:mod:`lenssim.rendering.rows`), and the bands are stitched in row order before diffraction and the
sensor pipeline run on the whole image. So a tiled render is the untiled render, whatever the
number of bands and wherever they ran (locally, with ``jobs`` processes or on Dask). This holds in
the JIT variants with the independent sampler (the defaults); in a scalar variant or with another
sampler a band is a film crop window with its own seed
(:func:`lenssim.rendering.renderer.band_seed`): the same estimator with other samples, and the
image then depends on the number of bands (``docs/sweeps.md``).

No mitsuba or drjit here: the bands are rendered by :func:`lenssim.rendering.renderer.render`.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DASK_TIMEOUT_S",
    "DaskAddressError",
    "dask_client",
    "dask_client_kwargs",
    "fallback_warning",
    "plan_bands",
    "render_tiled",
    "tiles_record",
    "worker_pool",
]

#: Seconds to wait for a Dask scheduler before giving up (distributed's own default is 30).
DASK_TIMEOUT_S = 5.0
_DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")


#: Seconds between a worker's checks that its parent is alive (where prctl is not available).
PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(parent_pid: int) -> None:
    """Worker initializer: end this process when the parent that started it dies, even by SIGKILL.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, after which the kernel kills the worker when its
    parent exits (strictly: when the parent's thread that spawned it exits; the pools here are
    used from one thread, start to end). A parent that died before the call is not noticed by the
    kernel, so the parent pid is checked right after: a worker already re-parented exits at once.
    Elsewhere (or where prctl fails) a daemon thread polls the parent pid every
    :data:`PARENT_POLL_S` seconds.
    """
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
        if os.getppid() != parent_pid:
            os._exit(1)
        if armed:
            return

    def watch():
        while os.getppid() == parent_pid:
            threading.Event().wait(PARENT_POLL_S)
        os._exit(1)

    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=watch, name="lenssim-parent-watch", daemon=True).start()


#: The resource tracker's warning filter: its "There appear to be N leaked semaphore objects to
#: clean up at shutdown" (multi-line, on stderr, after this process was killed) is dropped; the
#: tracker still removes them.
_TRACKER_WARNINGS = "ignore:resource_tracker:UserWarning"


def _start_quiet_resource_tracker() -> None:
    """Start Python's multiprocessing resource tracker (if it is not running yet) with its
    leak warning silenced: it passes ``sys.warnoptions`` to the tracker's command line, so the
    filter is added for the start only (the worker processes do not get it)."""
    from multiprocessing import resource_tracker

    saved = list(sys.warnoptions)
    sys.warnoptions.append(_TRACKER_WARNINGS)
    try:
        resource_tracker.ensure_running()
    finally:
        sys.warnoptions[:] = saved


@contextlib.contextmanager
def worker_pool(workers: int):
    """A ``ProcessPoolExecutor`` of ``workers`` spawned processes that die with this process.

    Spawned, not forked: drjit's threads do not survive a fork. Each worker runs
    :func:`die_with_parent`. When the block is left by an exception (a KeyboardInterrupt: Ctrl-C or
    SIGTERM) the workers are killed at once instead of finishing their tasks, and the pool is shut
    down. The resource tracker, which removes the pool's semaphores should this process be killed,
    is started without its multi-line leak warning (:func:`_start_quiet_resource_tracker`).
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    _start_quiet_resource_tracker()
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=die_with_parent, initargs=(os.getpid(),)
    )
    try:
        yield pool
    except BaseException:
        # CPython keeps the pool's processes in ``_processes`` (pid → Process) since 3.2.
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                proc.kill()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)


class DaskAddressError(Exception):
    """A malformed or unreachable ``--dask`` address; the message is one line."""


def plan_bands(height: int, count: int) -> list[tuple[int, int]]:
    """``count`` bands of near-equal height covering ``height`` rows: ``(first_row, rows)``.

    Examples
    --------
    >>> plan_bands(10, 3)
    [(0, 4), (4, 3), (7, 3)]
    """
    count = max(1, min(int(count), int(height)))
    base, extra = divmod(int(height), count)
    out, first = [], 0
    for k in range(count):
        rows = base + (1 if k < extra else 0)
        out.append((first, rows))
        first += rows
    return out


def dask_client_kwargs(address) -> dict:
    """``Client`` keywords for a scheduler address: ``host:port``, ``SCHEME://host:port`` or the
    path of an existing scheduler file. Raises DaskAddressError for anything else (no network)."""
    text = str(address).strip()
    expected = "expected HOST:PORT, SCHEME://HOST:PORT or an existing scheduler file"
    if "://" not in text and text and Path(text).is_file():
        return {"scheduler_file": text}
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme not in _DASK_SCHEMES:
        raise DaskAddressError(f"got {text!r}; unknown scheme {scheme!r} (one of {', '.join(_DASK_SCHEMES)})")
    if scheme == "inproc":
        return {"address": text}
    host, colon, port = rest.rpartition(":")
    if not colon or not host.strip("[]") or not port.isdigit() or not 0 < int(port) < 65536:
        raise DaskAddressError(f"got {text!r}; {expected}")
    return {"address": text if sep else f"tcp://{text}"}


def dask_client(address, timeout_s: float | None = None):
    """A ``distributed.Client`` for ``address`` (or the client given) and a function that closes
    what this call opened. Raises DaskAddressError for a malformed address or a scheduler that
    does not answer within ``timeout_s`` (default DASK_TIMEOUT_S)."""
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - the dask extra is not installed
        raise ImportError("--dask needs dask.distributed: pip install 'lenssim[dask]'") from exc
    if isinstance(address, Client):
        return address, lambda: None
    kwargs = dask_client_kwargs(address)
    try:
        client = Client(**kwargs, set_as_default=False, timeout=timeout_s or DASK_TIMEOUT_S)
    except (OSError, ValueError, TimeoutError) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        where = kwargs.get("address", kwargs.get("scheduler_file"))
        raise DaskAddressError(f"cannot reach {where} ({reason})") from None
    return client, client.close


def render_band(arg, band: tuple[int, int, int], variant: str | None = None) -> tuple[int, Any]:
    """Render one band (first_row, rows, index) of the scene ``arg`` (see :mod:`lenssim.sweep`);
    module-level so that a worker process or a Dask worker can run it."""
    from lenssim.rendering import renderer
    from lenssim.sweep import _load

    loaded = _load(arg, [])
    return band[0], renderer.render(loaded, variant=variant, band=band)


def render_tiled(
    scene,
    bands: int,
    *,
    overrides=(),
    variant: str | None = None,
    jobs: int = 1,
    dask: str | Any | None = None,
):
    """Render ``scene`` in ``bands`` row bands and stitch them into one RenderResult.

    Parameters
    ----------
    scene
        A scene file path, a :class:`~lenssim.scene.loader.LoadedScene` or a mapping.
    bands
        Number of row bands (at most the image height).
    jobs, dask
        Worker processes, or a Dask scheduler address (or a ``distributed.Client``).
    """
    from lenssim.rendering import renderer
    from lenssim.sweep import _load, _scene_arg

    arg = _scene_arg(scene, list(overrides))
    loaded = _load(arg, [])
    w, h = loaded.geometry().resolution
    plan = [(first, rows, k) for k, (first, rows) in enumerate(plan_bands(h, bands))]
    if dask is not None:
        client, close = dask_client(dask)
        try:
            futures = [client.submit(render_band, arg, b, variant, pure=False) for b in plan]
            parts = [f.result() for f in futures]
        finally:
            close()
    elif jobs > 1 and len(plan) > 1:
        with worker_pool(min(jobs, len(plan))) as pool:
            parts = list(pool.map(render_band, [arg] * len(plan), plan, [variant] * len(plan)))
    else:
        parts = [render_band(arg, b, variant) for b in plan]
    parts.sort(key=lambda p: p[0])
    first = parts[0][1]
    from lenssim.rendering.rows import exact_rows_reason

    reason = exact_rows_reason(first.variant, loaded.scene.render.sampler)
    image = np.concatenate([p[1].image for p in parts], axis=0)
    result = renderer.RenderResult(
        image=image,
        geometry=loaded.geometry(),
        variant=first.variant,
        spp=first.spp,
        seed=first.seed,
        passes=first.passes,
        render_seconds=sum(p[1].render_seconds for p in parts),
        spectral_film=first.spectral_film,
        time=first.time,
        tiles=tiles_record(len(plan), reason),
        spp_rendered=first.spp_rendered,
    )
    return renderer.finish(result, loaded)


def tiles_record(bands: int, reason: str | None) -> dict:
    """``meta.json → tiles``: the band count, whether the bands are the untiled render's rows bit
    for bit (``exact_rows``) and, where not, why (``reason``; the bands are then film crop windows
    with their own seeds, an image that depends on the band count).

    Examples
    --------
    >>> tiles_record(3, None)
    {'bands': 3, 'exact_rows': True, 'reason': None}
    """
    return {"bands": int(bands), "exact_rows": reason is None, "reason": reason}


def fallback_warning(record: dict | None) -> str | None:
    """The one warning line for a tiled render whose bands are not the untiled rows, or None.

    Examples
    --------
    >>> fallback_warning(tiles_record(3, None)) is None
    True
    >>> fallback_warning(tiles_record(3, "the scalar variants seed their samplers by spiral block"))[:40]
    'lenssim: warning: --tiles 3: the scalar '
    """
    if record is None or record["exact_rows"]:
        return None
    return (
        f"lenssim: warning: --tiles {record['bands']}: {record['reason']}, so each band is a film crop "
        "window with its own seed: the image is not the untiled one bit for bit and depends on the "
        "number of bands (meta.json -> tiles)"
    )
