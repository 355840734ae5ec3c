"""Make docs/gui-screenshot.png: pracmln's query GUI showing a learned memory.

    .venv/bin/python tools/gui_screenshot.py [--out docs/gui-screenshot.png]

Learns a small memory with memory_builder from the synthetic episodes of
tests/helpers/gui_support.py (MUGs and a CUP taken from the kitchen_sink_block,
two of them failing), starts a private Xvfb server (Xvfb must be installed:
tools/ensure_xvfb.sh), opens the memory in the query GUI exactly as
``robot-memory gui --memory DIR`` does, selects FastExact in the method list,
presses Start and saves the window as a palette PNG.  Nothing outside a
temporary folder and the output file is written (pracmln's settings and the
GUI's project copy go to temporary XDG folders).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import tkinter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

GEOMETRY = "1000x1330+0+0"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "gui-screenshot.png")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="gui-screenshot-") as tmp:
        tmp = Path(tmp)
        os.environ["XDG_DATA_HOME"] = str(tmp / "xdg-data")  # pracmln's GUI settings
        os.environ["XDG_CACHE_HOME"] = str(tmp / "xdg-cache")  # the GUI's project copy

        from pracmln_fastexact import METHOD_NAME, gui

        from tests.helpers.gui_support import XvfbError, choose, find_button, learn_memory, pump, screenshot, xvfb

        memory_dir = learn_memory(tmp)
        try:
            server = xvfb("1400x1500x24")
            display = server.__enter__()
        except XvfbError as exc:
            print(f"gui_screenshot: {exc}", file=sys.stderr)
            return 1
        try:
            os.environ["DISPLAY"] = display
            root = tkinter.Tk()
            app = gui.start_query_gui(Path(memory_dir) / "memory.pracmln", master=root)
            root.geometry(GEOMETRY)
            pump(root)
            choose(app.list_methods, METHOD_NAME)
            find_button(app.frame, ">> Start Inference <<").invoke()
            pump(root, 10)
            if app.last_results is None:
                print(f"gui_screenshot: the query failed:\n{app.last_error}", file=sys.stderr)
                return 1
            for atom, p in sorted(app.last_results.items()):
                print(f"{p:.6f}  {atom}")
            shot = tmp / "shot.png"
            image = screenshot(root, display, shot)
            root.destroy()
        finally:
            server.__exit__(None, None, None)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        image.convert("RGB").quantize(colors=64).save(args.out, optimize=True)
    print(f"wrote {args.out} ({args.out.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
