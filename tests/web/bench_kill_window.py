"""What a kill -9 of the server loses: the window between a committed edit and its autosave on disk.

    python tests/web/bench_kill_window.py [--delays-ms 0,50,100,200,300,500,1000] [--repeats 5] [--steps 1]
                                          [--debounced-only]

Each trial is a fresh process on a fresh workspace that drives the server's own draft store
(`web.state.AppState`, as `vtt serve` does): `--steps` steps added and written, then one more committed
the way a tab commits it (the shared draft changed under the lock, then `DraftStore.changed`, which
returns before any tab redraws), then `--delays-ms` later the process kills itself with SIGKILL. The
parent reads the workspace's `state/draft.json` and counts the trials whose last step is gone. Prints,
per delay, the trials that lost the edit, and how long `changed` took (the time the editing tab waits).
With `--debounced-only` the last step is recorded without `changed`: only the debounced writer
(`AUTOSAVE_DEBOUNCE_S` after the last change) saves it, which is the window a commit would have without
the write before the redraw.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

TRIAL = r"""
import os, signal, sys, time
from web.builder import DraftCommand
from web.state import AppState
from web.workspace import Workspace

state = AppState(Workspace(sys.argv[1]))
delay_s, steps, debounced_only = float(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1"
for k in range(steps + 1):
    with state.lock:
        state.shared.add(DraftCommand("SEQ_WAIT" if k < steps else "VTT_UPDATE", {"duration_s": k + 1} if k < steps else {}),
                         "tab 1", state.shared.generation)
    t0 = time.perf_counter()
    if k < steps or not debounced_only:
        state.drafts.changed()
    took = time.perf_counter() - t0
    if k == steps - 1:
        state.save_draft()
print(f"{took * 1e3:.2f}", flush=True)
time.sleep(delay_s)
os.kill(os.getpid(), signal.SIGKILL)
"""


def trial(delay_s: float, steps: int, debounced_only: bool) -> tuple[bool, float]:
    """(the last edit was lost, ms that its `changed` took) for one killed process."""
    with tempfile.TemporaryDirectory(prefix="vtt-kill-") as tmp:
        out = subprocess.run([sys.executable, "-c", TRIAL, tmp, str(delay_s), str(steps), "1" if debounced_only else "0"], cwd=REPO, capture_output=True,
                             text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
        if out.returncode != -9:
            raise SystemExit(f"the trial did not die by SIGKILL (exit {out.returncode}):\n{out.stderr}")
        draft = json.loads((Path(tmp) / "state" / "draft.json").read_text())
        names = [c["cmd"] for c in draft["sequence"]["commands"]]
        return names != ["SEQ_WAIT"] * steps + ["VTT_UPDATE"], float(out.stdout.split()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delays-ms", default="0,50,100,200,300,500,1000")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=1, help="steps in the draft before the killed edit (the undo "
                    "history holds one state per step, up to its limit)")
    ap.add_argument("--debounced-only", action="store_true", help="the last step written by the debounced "
                    "writer alone (no `changed`)")
    args = ap.parse_args(argv)
    print("kill after [ms] | edits lost | changed() took [ms], median")
    for ms in (float(d) for d in args.delays_ms.split(",")):
        results = [trial(ms / 1000.0, args.steps, args.debounced_only) for _ in range(args.repeats)]
        lost = sum(1 for gone, _ in results if gone)
        took = sorted(t for _, t in results)[len(results) // 2]
        print(f"{ms:15.0f} | {lost:3d} of {len(results)} | {took:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
