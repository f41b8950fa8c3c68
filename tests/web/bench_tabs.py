"""Edit-to-every-tab latency with several browser tabs open on one server, and analyses per edit.

    python tests/web/bench_tabs.py [--tabs 6] [--edits 12] [--idle-s 10] [--hide /board] [--browsers]

Runs the UI in this process (so it can count the draft store's analyses) and opens `--tabs` headless
Chromium tabs on it. Each edit adds a SEQ_WAIT in the first tab with a duration no other step has; the
clock starts when the page clicks "Save step" and stops when the last tab's page holds the new step
(a MutationObserver in each page stamps the time). Prints each edit, then the median and p95 latency
and the analyses the store ran from the click until every tab showed the step, and for the whole edit
(the form opening and the typed value included).

It first watches the idle pages for `--idle-s` and prints their long tasks (over 50 ms). Each edit
also shows where the time went: when the server's commit began and returned (every tab's
panels refreshed and their messages queued), when the last tab's page got its first message of the
edit, and how long that page's main thread was busy in long tasks (over 50 ms) meanwhile; the summary
adds the share of the run each page's main thread spent in long tasks. WebGL runs in software: on a
busy machine the figures grow with the load, so compare runs made back to back.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.web.browser_harness import browser_context, fill_and_send, free_port, open_ui  # noqa: E402

WATCH = """marker => {
  window.__vttSeen = null;
  const done = () => {
    const text = document.body.textContent || "";
    return text.includes(marker) && !text.includes("being added");
  };
  if (done()) { window.__vttSeen = Date.now(); return; }
  const obs = new MutationObserver(() => {
    if (window.__vttSeen === null && done()) { window.__vttSeen = Date.now(); obs.disconnect(); }
  });
  obs.observe(document.body, {subtree: true, childList: true, characterData: true});
}"""


# when each batch of messages reaches the page's main thread (viser's client reads its websocket in a
# worker and posts each decoded batch), stamped before viser's own handler runs, in page time; and the
# main thread's long tasks (over 50 ms: a frame of the software-WebGL scene, a plot) as [start, ms]
FRAMES = """(() => {
  const Orig = window.Worker;
  window.__vttFrames = [];
  window.__vttLong = [];
  new PerformanceObserver(list => {
    for (const e of list.getEntries()) window.__vttLong.push([performance.timeOrigin + e.startTime, e.duration]);
  }).observe({type: "longtask"});
  window.Worker = class extends Orig {
    constructor(...args) {
      super(...args);
      this.addEventListener("message", () => window.__vttFrames.push(Date.now()));
    }
  };
})();"""


CLICK = """label => {
  const button = [...document.querySelectorAll("button")].find(b => b.textContent.trim() === label);
  const t = Date.now();
  button.click();
  return t;
}"""


@dataclass
class ServerStamps:
    """Wall-clock times (ms, the clock the pages' Date.now() reads) of the server's side of each edit:
    when the editing tab's commit began, and when it returned (every tab's panels refreshed)."""

    commit_in: list[float] = field(default_factory=list)
    commit_out: list[float] = field(default_factory=list)
    redrawn: list[float] = field(default_factory=list)


def _stamp_server(app: Any) -> ServerStamps:
    stamps = ServerStamps()
    for tab in app.tabs.values():
        panel = tab.sequence
        inner = panel.commit

        def commit(client: Any = None, inner: Any = inner) -> None:
            stamps.commit_in.append(1000.0 * time.time())
            try:
                inner(client)
            finally:
                stamps.commit_out.append(1000.0 * time.time())

        panel.commit = commit  # type: ignore[method-assign]
        panel.redrawn.subscribe(lambda _: stamps.redrawn.append(1000.0 * time.time()))
    return stamps


def idle_long_tasks(pages: list[Any], idle_s: float) -> None:
    """Print each page's long tasks while nothing happens for `idle_s` (viser's render heartbeat draws a
    frame of the 3D scene each second: in software WebGL that frame is a long task)."""
    if idle_s <= 0:
        return
    t0_ms = 1000.0 * time.time()
    time.sleep(idle_s)
    for k, pg in enumerate(pages, start=1):
        spans = [d for s0, d in pg.evaluate("() => window.__vttLong") if s0 >= t0_ms]
        print(f"idle tab {k}: {len(spans)} long tasks in {idle_s:.0f} s, {sum(spans):.0f} ms in all "
              f"({100.0 * sum(spans) / (1000.0 * idle_s):.0f} % of the time), longest {max(spans, default=0):.0f} ms",
              flush=True)


def percentile(values: list[float], q: float) -> float:
    """The q-quantile (0..1) by linear interpolation between the sorted values."""
    s = sorted(values)
    pos = q * (len(s) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tabs", type=int, default=6)
    ap.add_argument("--edits", type=int, default=12)
    ap.add_argument("--idle-s", type=float, default=10.0,
                    help="first watch the idle pages this long: their long tasks with no edit going on")
    ap.add_argument("--hide", action="append", default=[], metavar="NODE",
                    help="remove this 3D scene node (and its children) once the tabs are open, e.g. /board "
                         "(the two images) or /site (the terrain): what does a frame of the pages cost without it?")
    ap.add_argument("--browsers", action="store_true",
                    help="each tab in a browser of its own (as planners on their own machines; here they still "
                         "share the cores), not all tabs in one browser sharing its GPU process")
    ap.add_argument("--no-timeline-plot", action="store_true",
                    help="the tabs' timeline plots are not drawn (is the plot what the pages wait for?)")
    args = ap.parse_args(argv)

    import viser
    from playwright import sync_api

    from web.app import build_app
    from web.state import AppState
    from web.workspace import Workspace

    ws = Workspace(Path(tempfile.mkdtemp(prefix="vtt-bench-tabs-")) / "ws")
    port = free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    state = AppState(ws)
    app = build_app(server, state)
    url = f"http://127.0.0.1:{port}/"
    latencies: list[float] = []
    busy_share: list[float] = []
    after_click: list[int] = []
    whole: list[int] = []
    srv_in_all: list[float] = []
    srv_work: list[float] = []
    try:
        with sync_api.sync_playwright() as pw, contextlib.ExitStack() as stack:
            contexts = [stack.enter_context(browser_context(pw)) for _ in range(args.tabs if args.browsers else 1)]
            for ctx in contexts:
                ctx.add_init_script(FRAMES)
            pages = [open_ui(contexts[k % len(contexts)], url) for k in range(args.tabs)]
            server_ms = _stamp_server(app)
            if args.no_timeline_plot:
                for tab in app.tabs.values():
                    if tab.planner is not None:
                        tab.planner.timeline.later = lambda key, draw: None
            for node in args.hide:
                server.scene.remove_by_name(node)
            for pg in pages:
                pg.get_by_role("tab", name="Sequence", exact=True).click()
            idle_long_tasks(pages, args.idle_s)
            editor = pages[0]
            run_start_ms = 1000.0 * time.time()
            editor.get_by_label("Command", exact=True).click()
            editor.get_by_role("option", name="SEQ_WAIT", exact=True).click()
            for k in range(args.edits):
                marker = f"duration_s={7001 + k}"
                start = state.drafts.analyser.computed
                editor.get_by_role("button", name="Add command", exact=True).click()
                field = editor.get_by_label("duration_s [s] *")
                fill_and_send(field, str(7001 + k))
                editor.get_by_text(marker, exact=False).first.wait_for()  # the form's own view drawn
                time.sleep(0.3)  # let the form's redraw settle: the clock is for the commit alone
                for pg in pages:
                    pg.evaluate(WATCH, marker)
                before = state.drafts.analyser.computed
                # clicked from the page itself: Playwright's own click waits for the page to settle
                # (animation frames, slow with software WebGL) before it clicks
                del server_ms.redrawn[:]
                t0_ms = float(editor.evaluate(CLICK, "Save step"))
                seen: list[float] = []
                for pg in pages:
                    pg.wait_for_function("() => window.__vttSeen !== null", timeout=60_000)
                    seen.append(float(pg.evaluate("() => window.__vttSeen")))
                latency = max(seen) - t0_ms
                frames = [[f for f in pg.evaluate("() => window.__vttFrames") if f >= server_ms.commit_in[-1]]
                          for pg in pages]
                first_frame = max(min(f, default=float("nan")) for f in frames) - t0_ms
                last = pages[seen.index(max(seen))]
                busy = sum(min(s0 + d, max(seen)) - max(s0, t0_ms) for s0, d in last.evaluate("() => window.__vttLong")
                           if s0 < max(seen) and s0 + d > t0_ms)
                srv_in, srv_out = server_ms.commit_in[-1] - t0_ms, server_ms.commit_out[-1] - t0_ms
                srv_in_all.append(srv_in)
                srv_work.append(srv_out - srv_in)
                latencies.append(latency)
                after_click.append(state.drafts.analyser.computed - before)
                whole.append(state.drafts.analyser.computed - start)
                print(f"edit {k + 1:2d}: every tab shows it after {latency:6.0f} ms "
                      f"(first {min(seen) - t0_ms:5.0f} ms); analyses {after_click[-1]} after the click, "
                      f"{whole[-1]} for the whole edit; server: commit in at {srv_in:4.0f} ms, out at {srv_out:4.0f} ms "
                      f"({len(server_ms.redrawn)} tab redraws); the last tab's first message at {first_frame:4.0f} ms, "
                      f"its main thread in long tasks {busy:4.0f} ms of it",
                      flush=True)
            run_ms = 1000.0 * time.time() - run_start_ms
            for pg in pages:
                spans = pg.evaluate("() => window.__vttLong")
                busy_share.append(sum(d for s0, d in spans if s0 >= run_start_ms) / run_ms)
    finally:
        state.drafts.close()
        server.stop()
    print(f"{args.tabs} tabs, {args.edits} edits: latency median {statistics.median(latencies):.0f} ms, "
          f"p95 {percentile(latencies, 0.95):.0f} ms, max {max(latencies):.0f} ms; analyses per edit after "
          f"the click {statistics.mean(after_click):.2f} (max {max(after_click)}), for the whole edit "
          f"{statistics.mean(whole):.2f} (max {max(whole)}); server time per commit median "
          f"{statistics.median(srv_work):.0f} ms (max {max(srv_work):.0f}), click to server median "
          f"{statistics.median(srv_in_all):.0f} ms; pages' main threads in long tasks "
          f"{100.0 * min(busy_share):.0f}-{100.0 * max(busy_share):.0f} % of the run")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
