"""What every browser test shares: Debian's Chromium with its flags, `vtt serve` started as a subprocess
until it prints its token URL, and a Playwright page on it. Imported by the tests/web/test_web_*browser*
modules and tests/web/bench_click_latency.py.

`require_chromium()` is called at a browser test module's import: in CI a missing Chromium fails the
run (the browser tests must run there, not skip); elsewhere the module is skipped.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SHOTS = REPO / "test-output" / "web"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 1440, "height": 810}
#: generous: the machines are shared, and the server renders the scene's pair before it prints its URL
START_TIMEOUT_S = 150.0
UI_TIMEOUT_MS = 60_000
DRYRUN_TIMEOUT_MS = 200_000
_URL_LINE = re.compile(r"vtt serve: (http://\S+)")


def require_chromium() -> Any:
    """playwright.sync_api, or a failure (CI) or a module skip (elsewhere) without Chromium."""
    if os.environ.get("CI") and not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make test` installs Debian's chromium", pytrace=False)
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        pytest.skip("Debian chromium is not installed (make browser)", allow_module_level=True)
    return sync_api


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Served:
    """A running `vtt serve`: its token URL, workspace and everything it printed so far."""

    url: str
    ws: Path
    log: list[str] = field(default_factory=list)
    #: the server process (a test may kill it; the block's end then only reaps it)
    proc: subprocess.Popen[str] | None = None

    def wait_for_line(self, pattern: re.Pattern[str], timeout_s: float) -> re.Match[str] | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in list(self.log):
                m = pattern.search(line)
                if m:
                    return m
            time.sleep(0.5)
        return None


@contextmanager
def serving(ws: Path, extra_args: Sequence[str] = (), *, start_timeout_s: float = START_TIMEOUT_S) -> Iterator[Served]:
    """`vtt serve` on a free loopback port and workspace `ws` until the block ends (then SIGINT)."""
    cmd = [sys.executable, "-m", "web.cli", "serve", "--port", str(free_port()), "--workspace", str(ws),
           *extra_args]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: queue.Queue[str] = queue.Queue()
    log: list[str] = []

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            log.append(line)
            lines.put(line)

    threading.Thread(target=pump, daemon=True).start()
    url = None
    deadline = time.monotonic() + start_timeout_s
    try:
        while url is None and time.monotonic() < deadline and proc.poll() is None:
            try:
                m = _URL_LINE.search(lines.get(timeout=1.0))
            except queue.Empty:
                continue
            url = m.group(1) if m else None
        if url is None:
            pytest.fail("vtt serve did not print its URL:\n" + "".join(log[-40:]))
        # the printed URL carries this start's access token; without it the server answers 403
        assert re.search(r"\?token=[A-Za-z0-9_-]{20,}$", url), url
        yield Served(url=url, ws=ws, log=log, proc=proc)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


@contextmanager
def chromium_context(sync_api: Any, *, viewport: dict[str, int] | None = None,
                     accept_downloads: bool = False) -> Iterator[Any]:
    """A fresh persistent Chromium context (its own profile folder, removed afterwards)."""
    with sync_api.sync_playwright() as pw, browser_context(pw, viewport=viewport,
                                                          accept_downloads=accept_downloads) as ctx:
        yield ctx


@contextmanager
def browser_context(pw: Any, *, viewport: dict[str, int] | None = None,
                    accept_downloads: bool = False) -> Iterator[Any]:
    """A fresh persistent Chromium context of a running Playwright `pw`: a browser of its own (its own
    renderer and GPU processes), with its own profile folder, removed afterwards."""
    profile = tempfile.mkdtemp(prefix="vtt-chromium-")
    ctx = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True,
                                                args=CHROMIUM_ARGS, viewport=viewport or VIEWPORT,
                                                accept_downloads=accept_downloads)
    ctx.set_default_timeout(UI_TIMEOUT_MS)
    try:
        yield ctx
    finally:
        ctx.close()
        shutil.rmtree(profile, ignore_errors=True)


def open_ui(ctx: Any, url: str) -> Any:
    """A new tab on the UI, once its canvas and the Pick tab are there."""
    pg = ctx.new_page()
    pg.goto(url)
    pg.wait_for_selector("canvas", timeout=UI_TIMEOUT_MS)
    pg.get_by_role("tab", name="Pick", exact=True).wait_for()
    return pg


@contextmanager
def ui_page(sync_api: Any, url: str, *, accept_downloads: bool = False) -> Iterator[Any]:
    """One Chromium tab on the UI (screenshots go to SHOTS)."""
    SHOTS.mkdir(parents=True, exist_ok=True)
    with chromium_context(sync_api, accept_downloads=accept_downloads) as ctx:
        yield open_ui(ctx, url)


#: between keys and before Enter, over viser's 50 ms client throttle (see `type_and_submit`)
KEY_DELAY_MS = 100


def type_and_submit(field: Any, text: str) -> None:
    """Type `text` into a text field of a viser form key by key, as a person does, then press Enter.

    viser 1.1.1's client sends the panel's messages through one 50 ms throttle that keeps only the
    latest message: a value typed within 50 ms before Enter (or the form's "changed" signal) is replaced
    by the submit and never reaches the server, which then commits what it had. Typed faster than that
    (Playwright's `fill` then Enter), the commit takes a stale value (measured: the first letter only)."""
    field.click()
    field.press("Control+a")
    field.press_sequentially(text, delay=KEY_DELAY_MS)
    time.sleep(KEY_DELAY_MS / 1000.0)
    field.press("Enter")


def fill_and_send(field: Any, text: str, *, enter: bool = True) -> None:
    """Fill a field of a viser form and wait out the client's 50 ms throttle (see `type_and_submit`), so
    the value reaches the server before the next key or click; then press Enter unless `enter` is False."""
    field.fill(text)
    time.sleep(KEY_DELAY_MS / 1000.0)
    if enter:
        field.press("Enter")


def scene_canvas(pg: Any) -> dict[str, float]:
    """The bounding box of the 3D canvas (the largest canvas on the page; plots have small ones)."""
    boxes = [c.bounding_box() for c in pg.query_selector_all("canvas")]
    boxes = [b for b in boxes if b is not None]
    return max(boxes, key=lambda b: b["width"] * b["height"])


def target_pixel(ws: Path) -> tuple[float, float]:
    """Where the default scene's target rock is in the left product the server shows (through the
    product's own flight model, independent of the UI)."""
    from ground.products import read_product
    from tracker.sim.scene import load_scene

    lefts = sorted((ws / "scene-products").rglob("*left*.img"))
    assert lefts, "the server wrote no scene products"
    left = read_product(lefts[0])
    scene = load_scene("default")
    p_rover = left.T_site_rover.inverse().apply(np.asarray(scene.target.p_site_m, float))
    xy, _ = left.camera.project(p_rover)
    return float(xy[0]), float(xy[1])


AUTOSAVE_WAIT_S = 10.0  # the server writes the draft within a second of the last edit; a busy machine is slower


def saved_draft(ws: Path, until: Any = None, *, timeout_s: float = AUTOSAVE_WAIT_S) -> dict[str, Any]:
    """The autosaved draft of `vtt serve` on `ws` (state/draft.json), once `until(draft)` holds (or
    `timeout_s` passed: the caller's assert then shows what was there)."""
    import json

    path = ws / "state" / "draft.json"
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            draft: dict[str, Any] = json.loads(path.read_text())
        except (OSError, ValueError):
            draft = {}
        if (draft and (until is None or until(draft))) or time.monotonic() > deadline:
            return draft
        time.sleep(0.1)
