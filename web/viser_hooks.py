"""Every place the UI reaches into viser's internals, in one module: the websocket `serve` call that the
access checks wrap, the upload-transfer messages and buffers that the upload guard watches, a GUI
component's uuid, and a client's live connection.

viser has no public API for these. pyproject.toml bounds viser to the series they were written for
(1.1), and tests/web/test_viser_hooks.py is the canary: it fails on a viser where one of them does not
take. Each function returns None (or raises `ViserHookError` where the caller must not go on without it)
rather than guessing.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from tracker.errors import VttError

ServeFn = Callable[..., Any]


class ViserHookError(VttError):
    """This viser lacks an internal the UI hooks into."""


class _Delegate:
    """A module stand-in: the given attributes replaced, everything else read from `real`."""

    def __init__(self, real: Any, **overrides: Any) -> None:
        self._real = real
        self.__dict__.update(overrides)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)


_SERVE_HOOK_LOCK = threading.Lock()


@contextmanager
def wrapped_websocket_serve(wrap: Callable[[ServeFn], ServeFn]) -> Iterator[list[bool]]:
    """Inside the block, viser's call to `websockets.asyncio.server.serve` goes to `wrap(real_serve)`.

    viser 1.1 serves its page and its websocket from one such call in its server thread
    (viser/infra/_infra.py), made while `viser.ViserServer` is constructed: construct it inside the block.
    Yields a list that holds True once the wrapped serve was called, so the caller can refuse to go on
    when the hook did not take. Servers constructed concurrently wait for each other.
    """
    try:
        from viser.infra import _infra

        real_ws = _infra.websockets
        real_serve = real_ws.asyncio.server.serve
    except (ImportError, AttributeError) as err:
        raise ViserHookError(f"this viser serves no websockets.asyncio.server.serve to wrap: {err}") from err
    called: list[bool] = []
    inner = wrap(real_serve)

    def serve(*args: Any, **kwargs: Any) -> Any:
        called.append(True)
        return inner(*args, **kwargs)

    proxy = _Delegate(real_ws, asyncio=_Delegate(real_ws.asyncio, server=_Delegate(real_ws.asyncio.server,
                                                                                     serve=serve)))
    with _SERVE_HOOK_LOCK:
        _infra.websockets = proxy  # type: ignore[assignment]
        try:
            yield called
        finally:
            _infra.websockets = real_ws


def component_uuid(handle: Any) -> str | None:
    """The uuid viser's messages use for a GUI component (a button's uploads name it), or None."""
    uuid = getattr(getattr(handle, "_impl", None), "uuid", None)
    return uuid if isinstance(uuid, str) else None


@dataclass(frozen=True)
class UploadHooks:
    """What the upload guard needs of one GUI: its buffered transfers, message (un)registration, and the
    message types of a transfer's start and of each part."""

    buffered_transfers: dict[str, Any]
    register: Callable[[type, Callable[[Any, Any], None]], None]
    unregister: Callable[[type, Callable[[Any, Any], None]], None]
    start_message: type
    part_message: type


def upload_hooks(gui: Any) -> UploadHooks | None:
    """The upload internals of a viser GUI (the server's or a client's), None where this viser lacks them."""
    try:
        from viser import _messages

        states = gui._current_file_upload_states
        interface = gui._websock_interface
        hooks = UploadHooks(states, interface.register_handler, interface.unregister_handler,
                            _messages.FileTransferStartUpload, _messages.FileTransferPart)
    except (ImportError, AttributeError):
        return None
    return hooks if isinstance(states, dict) else None


def live_connection(server: Any, client_id: Any) -> Any | None:
    """The websocket connection of a connected client (to close it), None if unknown here."""
    conns = getattr(getattr(server, "_websock_server", None), "_live_connections", None)
    return conns.get(client_id) if isinstance(conns, dict) else None


def plotly_json(handle: Any, figure: Any) -> str | None:
    """The text a Plotly handle sends for `figure` (viser merges the handle's config into it), made once
    so that tabs showing the same figure share it; None where this viser keeps no such text."""
    if not hasattr(handle, "_plotly_json_str"):
        return None
    import json

    text = figure.to_json()
    config = getattr(handle, "_config", None)
    if config is not None:
        plot = json.loads(text)
        plot["config"] = {**plot.get("config", {}), **config}
        text = json.dumps(plot)
    return str(text)


def set_plotly_json(handle: Any, figure: Any, text: str | None) -> None:
    """Show `figure` on a Plotly handle from its text as `plotly_json` made it (None: through viser's own
    setter, which encodes it again)."""
    if text is None or not hasattr(handle, "_plotly_json_str"):
        handle.figure = figure
        return
    handle._figure = figure
    handle._plotly_json_str = text
