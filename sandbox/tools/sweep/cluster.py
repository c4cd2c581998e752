"""Connecting a sweep to Ray: a local Ray, or a cluster at ``--ray-address``.

``ray://HOST:PORT`` addresses use the Ray client (the ``ray`` extra installs it:
``pip install 'skidsteer[ray]'``); ``HOST:PORT`` joins a cluster from one of its nodes.
Before Ray is asked, the address is probed with a TCP connection, so an unreachable
address fails within ``--ray-timeout`` seconds (default 30) with one line, exit code 2.

On a cluster, the package travels with the job: the runtime environment carries the
``sandbox`` and ``controllers`` packages (``py_modules``) and asks Ray to pip-install the
package's dependencies on the nodes (``pip``), so the nodes need only Ray itself.
"""

from __future__ import annotations

import socket
import threading
from importlib.metadata import PackageNotFoundError, requires
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from sandbox.world.errors import SweepError

CLIENT_PORT = 10001
"""The Ray client's default port (``ray start --head`` listens there)."""

GCS_PORT = 6379
"""The port of a cluster's head (GCS) by default."""


def split_address(address: str) -> tuple[str, int]:
    """The host and port of a Ray address.

    >>> split_address("ray://head.example:10001"), split_address("head.local")
    (('head.example', 10001), ('head.local', 6379))
    """
    client = address.startswith("ray://")
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = parts.port
    except ValueError:
        raise SweepError(f"--ray-address {address!r}: the port is not a number") from None
    if not parts.hostname:
        raise SweepError(f"--ray-address {address!r}: expected ray://HOST:PORT or HOST:PORT")
    return parts.hostname, port or (CLIENT_PORT if client else GCS_PORT)


def probe(address: str, timeout_s: float) -> None:
    """Fail fast when nothing listens at ``address``.

    Raises:
        SweepError: no TCP connection within ``timeout_s`` seconds.
    """
    host, port = split_address(address)
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise SweepError(
            f"--ray-address {address!r}: cannot reach {host}:{port} within {timeout_s:g} s "
            f"({exc.strerror or exc}); is the cluster's head running (ray start --head)?"
        ) from None


def runtime_env() -> dict[str, Any]:
    """The runtime environment that brings this package and its dependencies to the nodes."""
    import controllers
    import sandbox

    modules = [str(Path(m.__file__ or "").parent) for m in (sandbox, controllers)]
    try:
        needs = [r for r in requires("skidsteer") or [] if "extra ==" not in r]
    except PackageNotFoundError:  # pragma: no cover - a bare source tree
        needs = []
    env: dict[str, Any] = {"py_modules": modules}
    if needs:
        env["pip"] = needs
    return env


def connect_ray(address: str | None, timeout_s: float) -> tuple[Any, bool]:
    """Import and start Ray: ``(ray, started)``, ``started`` when this call initialised it.

    Raises:
        SweepError: Ray (or its client, for ``ray://``) is not installed, the address is
            unreachable, or connecting takes longer than ``timeout_s`` seconds.
    """
    try:
        import ray
    except ImportError:
        raise SweepError("--executor ray needs ray: pip install 'skidsteer[ray]'") from None
    if ray.is_initialized():
        return ray, False
    kwargs: dict[str, Any] = {"log_to_driver": False}
    if address and address not in ("auto", "local"):
        probe(address, timeout_s)
        kwargs["runtime_env"] = runtime_env()
    failure: list[BaseException] = []

    def init() -> None:
        try:
            ray.init(address=address, **kwargs)
        except BaseException as exc:  # reported by the caller's thread
            failure.append(exc)

    worker = threading.Thread(target=init, name="ray-connect", daemon=True)
    worker.start()
    worker.join(timeout_s if address else None)
    where = f"--ray-address {address!r}" if address else "--executor ray"
    if worker.is_alive():
        raise SweepError(f"{where}: Ray did not connect within {timeout_s:g} s")
    if failure:
        exc = failure[0]
        if isinstance(exc, ImportError):
            raise SweepError(
                f"{where}: {exc}; ray:// addresses need the Ray client: "
                "pip install 'skidsteer[ray]'"
            ) from None
        first_line = (str(exc).strip().splitlines() or [""])[0]
        raise SweepError(f"{where}: Ray failed to start: {type(exc).__name__}: {first_line}")
    return ray, True
