"""The runs on an existing Dask distributed cluster: the scheduler's address checked before
any Client is built, runs submitted as tasks and lost ones submitted again (see
:mod:`hexarot.montecarlo`)."""

from __future__ import annotations

import socket
import time

from ..errors import HexarotError, InvalidInputError
from .rows import _error_row

#: how often a run lost with its Dask worker is submitted again before it is reported lost
#: (as :data:`~hexarot.montecarlo.local.LOCAL_ATTEMPTS` locally)
DASK_ATTEMPTS = 3
#: seconds to wait for a Dask scheduler's handshake before refusing the address
DASK_TIMEOUT = 5.0
#: seconds to wait for a TCP connection to the scheduler's port (checked before the Client)
DASK_CONNECT_TIMEOUT = 2.5


def _dask_case(case, scenario, controller, params, duration, torque_limit) -> dict:
    return case(scenario, controller, params, duration, torque_limit)



def _check_dask_address(address: str) -> None:
    """Refuse, before any Client is built, an address Dask cannot parse or whose host does
    not take a TCP connection within :data:`DASK_CONNECT_TIMEOUT` (a Client that fails to
    start may hang in its destructor and print from there)."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address, strict=False)
        registry.get_backend(scheme)
        if scheme not in ("tcp", "tls", "ws", "wss"):
            return  # (inproc, ucx: no TCP port to try)
        host, port = parse_host_port(loc)
    except ValueError as exc:
        raise InvalidInputError(f"{address!r} is not a Dask scheduler address ({exc}); give "
                                "one such as tcp://HOST:8786") from None
    if not host or not 0 < int(port) < 65536:
        raise InvalidInputError(f"{address!r} is not a Dask scheduler address (host {host!r}, "
                                f"port {port}); give one such as tcp://HOST:8786")
    try:
        socket.create_connection((host, int(port)), timeout=DASK_CONNECT_TIMEOUT).close()
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc)
                                                                 or type(exc).__name__)
        raise InvalidInputError(f"cannot reach the Dask scheduler at {address!r}: {why} (no "
                                f"TCP connection to {host}:{port} within "
                                f"{DASK_CONNECT_TIMEOUT:g} s)") from None
    _probe_handshake(address)


def _probe_handshake(address: str) -> None:
    """Refuse ``address`` unless a Dask handshake completes there within
    :data:`DASK_TIMEOUT` s. (distributed's Client bounds the TCP connect by its timeout but
    not the handshake read: a port that accepts and stays silent would hang it for ever.)
    Run in a thread of its own, so that a caller's running event loop (Jupyter) is no
    obstacle."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from distributed.comm import connect

    async def probe() -> None:
        comm = await asyncio.wait_for(connect(address, timeout=DASK_TIMEOUT), DASK_TIMEOUT)
        await comm.close()

    with ThreadPoolExecutor(1) as ex:
        try:
            ex.submit(asyncio.run, probe()).result()
        except Exception as exc:
            if isinstance(exc, (TimeoutError, asyncio.TimeoutError)):
                what = f"no Dask handshake within {DASK_TIMEOUT:g} s"
            else:
                detail = str(exc).splitlines()[0][:160] if str(exc) else ""
                what = f"the Dask handshake failed ({type(exc).__name__}: {detail})"
            raise InvalidInputError(f"cannot reach the Dask scheduler at {address!r}: the "
                                    f"port takes connections but {what}") from None


def _dask_client(address):
    """``(client, own)``: a Client connected to ``address`` (an address, a Client or a cluster;
    ``own``: ours to close), or :class:`InvalidInputError` saying why not."""
    try:
        from distributed import Client
    except ImportError:
        raise InvalidInputError("--dask needs the optional dependency 'distributed' (pip "
                                "install 'hexarot[dask]')") from None
    if not isinstance(address, str):  # a Client (or a cluster) given by a library user
        if isinstance(address, Client):
            return address, False
        address = getattr(address, "scheduler_address", address)
        if not isinstance(address, str):
            raise InvalidInputError("dask must be a scheduler address, a distributed.Client "
                                    f"or a cluster, got {address!r}")
    _check_dask_address(address)
    try:
        return Client(address, timeout=DASK_TIMEOUT, set_as_default=False), True
    except Exception as exc:  # (e.g. garbage for a handshake: a MemoryError from numpy)
        _discard_client(exc, Client)
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise InvalidInputError(f"cannot reach the Dask scheduler at {address!r}: its "
                                f"Client did not start within {DASK_TIMEOUT:g} s "
                                f"({type(exc).__name__}: {detail[:160]})") from None


def _discard_client(exc: BaseException, client_type) -> None:
    """Mark closed the Client whose constructor raised ``exc`` (found in the traceback), and
    stop its IO loop. Its destructor would otherwise try to close it through the broken
    connection, wait 10 s and print a TimeoutError traceback ("Exception ignored in
    Client.__del__") after the refusal was reported."""
    import contextlib

    tb = exc.__traceback__
    while tb is not None:
        half = tb.tb_frame.f_locals.get("self")
        if isinstance(half, client_type):
            with contextlib.suppress(Exception):
                half.status = "closed"
                half._loop_runner.stop(timeout=1)
            return
        tb = tb.tb_next


def _run_dask(todo, submit_args, client, stop, keep, lost, case):
    """Runs as Dask tasks keyed by run index on ``client``. The scheduler already moves the
    tasks of a worker that died to another one (up to its ``allowed-failures``); a task lost
    anyway (``KilledWorker``) is submitted again, up to :data:`DASK_ATTEMPTS` times, then
    reported lost (``lost(params, message)``). A task that raised (after ``retries``) is a
    row with cause ``error`` (a HexarotError stops the sweep, as locally). A row is kept once
    per run index whatever arrives twice."""
    import uuid

    from distributed import KilledWorker, as_completed

    tag = uuid.uuid4().hex[:8]
    by_key: dict[str, tuple] = {}
    seen: set[int] = set()

    def submit(p, attempt):
        key = f"hexarot-mc-{tag}-{p.run}-{attempt}"
        fut = client.submit(_dask_case, case, *submit_args(p), key=key, retries=1, pure=False)
        by_key[fut.key] = (p, attempt)
        return fut

    queue = iter(todo)
    window = 8 * max(1, sum(client.nthreads().values()))
    ac = as_completed([], loop=client.loop, with_results=False)
    for p in queue:
        ac.add(submit(p, 0))
        if ac.count() >= window:
            break
    stopped = False
    while not ac.is_empty():
        batch = ac.next_batch(block=True) if not stop else _next_polling(ac, stop)
        for fut in batch or ():
            p, attempt = by_key.pop(fut.key)
            if fut.status == "finished":
                row = fut.result()
                if row["run"] not in seen:
                    seen.add(row["run"])
                    keep(row)
            elif fut.status == "cancelled":
                continue
            elif not isinstance(exc := fut.exception(), KilledWorker):
                if isinstance(exc, HexarotError):
                    raise exc
                if p.run not in seen:
                    seen.add(p.run)
                    keep(_error_row(p, exc))
            elif attempt + 1 < DASK_ATTEMPTS:
                ac.add(submit(p, attempt + 1))
            else:
                lost(p, f"lost after {DASK_ATTEMPTS} attempts: {type(exc).__name__}: {exc}")
                seen.add(p.run)
            if not stopped:
                for q in queue:
                    ac.add(submit(q, 0))
                    break
        if stop is not None and stop() and not stopped:
            stopped = True
            queue = iter(())
            futs = list(ac.futures)
            ac.clear()
            client.cancel(futs)


def _next_polling(ac, stop):
    """The next batch of finished futures, waking every 0.2 s to poll ``stop``."""
    while not ac.is_empty():
        if stop():
            return []
        batch = ac.next_batch(block=False)
        if batch:
            return batch
        time.sleep(0.2)
    return []
