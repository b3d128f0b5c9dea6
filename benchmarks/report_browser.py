"""Open a run report in headless Chromium: every image must load and every video must play.

Checks, in the real browser (Debian's ``chromium``, driven over the DevTools protocol): each ``<img>`` has
``naturalWidth > 0``; each ``<video>`` reaches ``readyState >= 2`` (a frame to show), starts playing (its
clock advances) and its poster image loads. Writes a full-page PNG screenshot and a JSON result; exits 1 and
names each broken element otherwise. Before the browser, a file check (no browser needed) opens every referenced
image and video; without Chromium only that runs, and the browser check is skipped with a message (exit 0
when the files are fine).

Usage::

    python benchmarks/report_browser.py                          # runs/default/report/index.html (make demo)
    python benchmarks/report_browser.py runs/toy/report/index.html --screenshot /tmp/shot.png

Writes ``docs/report_screenshot.png`` and ``benchmarks/results/report_browser.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from typing import Any
from urllib.parse import unquote

from _browser import Browser, BrowserError, find_chromium
from _results import write_json

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_REPORT = ROOT / "runs" / "default" / "report" / "index.html"
SCREENSHOT = ROOT / "docs" / "report_screenshot.png"
RESULTS = Path(__file__).parent / "results" / "report_browser.json"
WIDTH = 1200

_HELPERS = """const T = %(timeout_ms)d, sleep = ms => new Promise(r => setTimeout(r, ms));
  const until = async (ok, ms) => { const t0 = performance.now();
    while (!ok() && performance.now() - t0 < ms) await sleep(50); return ok(); };"""
LOADED = """(async () => { %(helpers)s await until(() => document.readyState === 'complete', T); })()"""
# Waits until each video has a frame to show (or an error), then a while more: Chromium's media controls keep
# their loading spinner on for a few seconds after the data is there.
SETTLE = """(async () => { %(helpers)s
  for (const v of document.querySelectorAll('video')) await until(() => v.readyState >= 2 || v.error, T);
  await sleep(%(settle_ms)d);
})()"""
# Then the checks; each video also plays, muted, for a moment: its clock must advance.
PROBE = """(async () => { %(helpers)s
  const images = [...document.images].map(i => ({src: i.getAttribute('src'), alt: i.alt, complete: i.complete,
    naturalWidth: i.naturalWidth, naturalHeight: i.naturalHeight}));
  const videos = [];
  for (const v of document.querySelectorAll('video')) {
    const r = {src: v.getAttribute('src') || (v.querySelector('source') || {}).src || null,
               poster: v.getAttribute('poster')};
    await until(() => v.readyState >= 2 || v.error, T);
    r.readyState = v.readyState; r.error = v.error ? `${v.error.code} ${v.error.message}` : null;
    r.videoWidth = v.videoWidth; r.videoHeight = v.videoHeight; r.duration = v.duration;
    r.played = false;
    if (v.readyState >= 2) {
      v.muted = true;
      try { await v.play(); } catch (e) { r.play_error = String(e); }
      r.played = await until(() => v.currentTime > 0, 5000); r.currentTime = v.currentTime;
      v.pause();
    }
    if (r.poster) {
      const p = new Image(); p.src = v.poster;
      await until(() => p.complete, T); r.posterWidth = p.naturalWidth;
    }
    videos.push(r);
  }
  const headings = [...document.querySelectorAll('h1, h2, h3')].map(h => h.textContent.trim());
  return {title: document.title, images, videos, headings};
})()"""


def problems(state: dict[str, Any]) -> list[str]:
    """The broken elements of a probed page (``PROBE``'s result), one sentence each; empty when all is well."""
    out = []
    for img in state["images"]:
        if not img["complete"] or img["naturalWidth"] <= 0:
            out.append(f"<img src={img['src']!r}> did not load (naturalWidth {img['naturalWidth']})")
    for v in state["videos"]:
        name = f"<video src={v['src']!r}>"
        if v["readyState"] < 2:
            out.append(f"{name} cannot play: readyState {v['readyState']} after the wait"
                       + (f", media error {v['error']}" if v["error"] else ""))
        elif not v["played"]:
            out.append(f"{name} has data but its clock did not advance when played ({v.get('play_error', 'no error')})")
        if v["poster"] is None:
            out.append(f"{name} has no poster (a blank box until played)")
        elif v.get("posterWidth", 0) <= 0:
            out.append(f"{name}: poster {v['poster']!r} did not load")
    return out


class _Media(HTMLParser):
    """Collects ``(tag, attribute, value)`` of every image source, video source and poster of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[tuple[str, str, str]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        for attr in {"img": ("src",), "video": ("src", "poster"), "source": ("src",)}.get(tag, ()):
            if a.get(attr):
                self.refs.append((tag, attr, a[attr]))


def static_problems(index: Path) -> list[str]:
    """Broken media found without a browser: each referenced file must exist and decode (PIL for images, one
    frame with PyAV for videos)."""
    import av
    from PIL import Image

    parser = _Media()
    parser.feed(index.read_text())
    out = []
    for tag, attr, ref in parser.refs:
        path = index.parent / unquote(ref)
        name = f"<{tag} {attr}={ref!r}>"
        if not path.is_file():
            out.append(f"{name}: file {path} is missing")
            continue
        try:
            if tag == "img" or attr == "poster":
                with Image.open(path) as im:
                    im.load()
            else:
                with av.open(str(path)) as c:
                    next(c.decode(video=0))
        except (OSError, ValueError, StopIteration, av.error.FFmpegError) as exc:
            out.append(f"{name}: {path.name} cannot be decoded ({type(exc).__name__}: {exc})")
    return out


def check(report: Path, screenshot: Path | None, executable: str, timeout: float = 30.0,
          settle: float = 4.0) -> dict[str, Any]:
    """Probe ``report`` in Chromium, screenshot it (``settle`` s after the videos have data), and return the
    probe's result with ``problems``."""
    t0 = time.perf_counter()
    with Browser(executable, timeout=timeout + 30) as browser:
        session = browser.open(report.resolve().as_uri(), WIDTH, 900)
        helpers = _HELPERS % {"timeout_ms": int(timeout * 1000)}
        browser.evaluate(session, LOADED % {"helpers": helpers})
        browser.fit(session, WIDTH)
        browser.evaluate(session, SETTLE % {"helpers": helpers, "settle_ms": int(settle * 1000)})
        if screenshot is not None:  # before anything plays: posters and controls as a reader first sees them
            browser.screenshot(session, screenshot)
        state = browser.evaluate(session, PROBE % {"helpers": helpers})
        version = browser.call("Browser.getVersion")["product"]
    return {"report": _shown(report), "browser": version, "seconds": round(time.perf_counter() - t0, 2),
            "screenshot": _shown(screenshot) if screenshot else None, **state, "problems": problems(state)}


def _shown(path: Path) -> str:
    """``path`` relative to the repository when inside it (the committed result names no home folder)."""
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", nargs="?", type=Path, default=DEFAULT_REPORT, help="the report's index.html")
    ap.add_argument("--screenshot", type=Path, default=SCREENSHOT, help="full-page PNG to write")
    ap.add_argument("--out", type=Path, default=RESULTS, help="JSON result to write")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds each element may take to load")
    ap.add_argument("--settle", type=float, default=4.0,
                    help="seconds to wait before the screenshot once the videos have data (the controls' spinner)")
    args = ap.parse_args(argv)
    if not args.report.is_file():
        hint = "run `make demo`, or pass the path of an index.html"
        if args.report == DEFAULT_REPORT:  # `make bench` on a fresh clone: nothing to check yet
            print(f"SKIP report_browser: no report at {args.report} ({hint})")
            return 0
        print(f"report_browser: no report at {args.report} ({hint})", file=sys.stderr)
        return 2
    broken = static_problems(args.report)
    for p in broken:
        print(f"BROKEN (file check): {p}", file=sys.stderr)
    exe = find_chromium()
    if exe is None:
        print(f"SKIP report_browser: no Chromium found (install Debian's `chromium`, or set CHROMIUM=/path); "
              f"file check only: {len(broken)} problems")
        return 1 if broken else 0
    try:
        res = check(args.report, args.screenshot, exe, args.timeout, args.settle)
    except BrowserError as exc:
        print(f"report_browser: {exc}", file=sys.stderr)
        return 2
    res["file_problems"] = broken
    write_json(res, args.out)
    print(f"{res['browser']}: {len(res['images'])} images, {len(res['videos'])} videos in {res['seconds']} s; "
          f"screenshot {res['screenshot']}; result {args.out}")
    for p in res["problems"]:
        print(f"BROKEN: {p}", file=sys.stderr)
    return 1 if res["problems"] or broken else 0


if __name__ == "__main__":
    sys.exit(main())
