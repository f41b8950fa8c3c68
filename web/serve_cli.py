"""`vtt serve`: start the planner's browser UI (viser) on a workspace folder and run until Ctrl-C.

Prints the URL, with this start's access token, once the page is ready (web/access.py checks Origin,
Host and the token on every request). `--no-token` is for loopback only; binding elsewhere prints a loud
warning: the token travels in clear over plain HTTP.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from tracker.errors import VttError
from tracker.support.cli_output import json_option


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("serve", parents=[json_option()], help="start the browser UI (pick targets, build and dry-run sequences)",
        description="Serve the VTT planner's browser UI. Open the printed URL in a browser.")
    p.add_argument("--port", type=int, default=8080, help="TCP port (default 8080)")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to bind (default 127.0.0.1; anything else exposes the UI, behind its token)")
    p.add_argument("--no-token", action="store_true",
                   help="serve without the access token (loopback --host only)")
    p.add_argument("--workspace", type=Path, default=None,
                   help="folder for picks, drafts, sequences and uploads (default $VTT_WORKSPACE or ./vtt-workspace)")
    p.add_argument("--scene", default="default", help="simulator scene for the 3D view and dry-runs (default 'default')")
    p.add_argument("--product", "--left", dest="product", type=Path, default=None,
                   help="left Navcam or Hazcam product to open instead of the scene pair (--left, as `vtt "
                        "designate` and `vtt terrain` name it, is the same option)")
    p.add_argument("--right", type=Path, default=None, help="right product (stereo partner of --product)")
    p.set_defaults(func=_serve)


def host_warning(host: str) -> str | None:
    """The loud warning for binding anywhere but the loopback interface (None for loopback)."""
    from web.access import LOOPBACK_HOSTS

    if host in LOOPBACK_HOSTS:
        return None
    bar = "=" * 78
    return (f"{bar}\nWARNING: vtt serve is binding to {host}: only the access token protects the UI,\n"
            "and it travels in clear over plain HTTP. Anyone who sees the URL can read and write the\n"
            "workspace and run dry-runs. Bind to 127.0.0.1 and use an SSH tunnel to share it.\n"
            f"{bar}\n")


def _serve(args: argparse.Namespace) -> int:
    from web.access import LOOPBACK_HOSTS, AccessPolicy, new_token, start_guarded_server, url_with_token
    from web.workspace import Workspace, default_workspace_dir

    if args.right is not None and args.product is None:
        raise VttError("--right needs --product (or --left: the left image)")
    if not 0 < args.port < 65536:
        raise VttError(f"--port must be 1..65535, got {args.port}")
    for flag, path in (("--product/--left", args.product), ("--right", args.right)):
        if path is not None and not path.is_file():
            raise VttError(f"{flag} {str(path)!r} is not a file")
    if args.no_token and args.host not in LOOPBACK_HOSTS:
        raise VttError(f"--no-token is for a loopback --host only ({', '.join(LOOPBACK_HOSTS)}), not {args.host}")
    warning = host_warning(args.host)
    if warning:
        sys.stderr.write(warning)
        sys.stderr.flush()

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    workspace = Workspace(args.workspace if args.workspace is not None else default_workspace_dir())

    from web.app import build_app
    from web.state import AppState

    state = AppState(workspace, scene_name=args.scene)
    policy = AccessPolicy(bind_host=args.host, token=None if args.no_token else new_token())
    server = start_guarded_server(args.host, args.port, policy, label="VTT ground tool", verbose=False)
    try:
        app = build_app(server, state, left=args.product, right=args.right)
        port = server.get_port()
        url = url_with_token(args.host, port, policy.token)
        if port != args.port:
            sys.stderr.write(f"vtt serve: port {args.port} was busy; serving on {port} instead\n")
        if args.json:
            from tracker.support.cli_output import emit_json

            emit_json({"url": url, "workspace": str(workspace.root), "scene": args.scene,
                       "problems": app.problems})
        else:
            sys.stdout.write(f"vtt serve: {url}  (workspace {workspace.root}; Ctrl-C to stop)\n")
        sys.stdout.flush()
        while True:
            time.sleep(3600.0)
    except KeyboardInterrupt:
        sys.stderr.write("vtt serve: stopped\n")
        return 0
    finally:
        server.stop()
        state.drafts.close()  # the last edits, written before the process goes
