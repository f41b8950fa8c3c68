"""Fixtures shared by the web tests: an in-process viser server on a free loopback port (one per test
module; each test resets its GUI), and a sequence builder with a dry-run panel on it (`panels`)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import pytest
import viser

from tests.web.browser_harness import free_port

if TYPE_CHECKING:
    from web.dryrun_panel import DryRunPanel
    from web.sequence_panel import SequencePanel
    from web.state import AppState

DRYRUN_TIMEOUT_S = 300.0


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield srv
    srv.stop()


class Panels(NamedTuple):
    """One state on a fresh workspace, its sequence builder and its dry-run panel (unpacks as the three)."""

    state: AppState
    seq: SequencePanel
    dry: DryRunPanel

    def run(self, kind: str = "sequence", timeout_s: float = DRYRUN_TIMEOUT_S) -> None:
        """Start the dry-run panel's run of the draft (or of the sol plan: `plan`) and wait until it is done."""
        assert self.dry.start(kind)
        deadline = time.monotonic() + timeout_s
        while self.state.dryrun.status == "running" and time.monotonic() < deadline:
            time.sleep(0.5)
        assert self.state.dryrun.status == "done", self.state.dryrun.error


@pytest.fixture()
def panels(server: viser.ViserServer, tmp_path: Path) -> Iterator[Panels]:
    from web.dryrun_panel import populate_dryrun_panel
    from web.scene_view import SceneView
    from web.sequence_panel import populate_sequence_panel
    from web.state import AppState
    from web.workspace import Workspace

    server.gui.reset()
    state = AppState(Workspace(tmp_path / "ws"))
    seq = populate_sequence_panel(server, state)
    dry = populate_dryrun_panel(server, state, SceneView(server, state))
    yield Panels(state, seq, dry)
    if dry._thread is not None:
        dry._thread.join(timeout=60)
    dry.stop_animation()
