"""Headless Chromium for the rendering tests: find or install it, load a page, screenshot it.

Debian's ``chromium`` package (``/usr/bin/chromium``) is used.  :func:`find_or_install_chromium`
installs it with ``apt-get`` when it is missing and the tests run as root (as CI does); otherwise
the caller skips with the reason it returns.

:func:`render` drives the browser over the DevTools protocol on a pipe
(``--remote-debugging-pipe``: no port is opened) so that it can tell console *errors* from other
console output (Chromium's ``--enable-logging=stderr`` prints every console level as
``INFO:CONSOLE``), see uncaught exceptions, and list every URL the page requested (a
self-contained page requests only ``file:``, ``data:`` and ``blob:`` URLs).  With
``evaluate=LAYOUT_JS`` it also measures the page's layout (:data:`LAYOUT_JS`).
:func:`screenshot` is the one-shot ``--screenshot`` command line, with console errors scanned
from stderr.

Flags are the ones this machine needs: ``--headless --no-sandbox --disable-gpu
--disable-quic --no-first-run --disable-background-networking --disable-component-update
--disable-sync`` and a fresh ``--user-data-dir``.  WebGL then runs on SwiftShader (software).
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "CHROMIUM_FLAGS",
    "WINDOW_SIZE",
    "LAYOUT_JS",
    "PageResult",
    "find_chromium",
    "find_or_install_chromium",
    "render",
    "screenshot",
    "image_stats",
    "is_blank",
    "layout_problems",
    "drawn_canvases",
]

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
WINDOW_SIZE = (1200, 900)

#: Measures a page after the screenshot: the document's width against the window's, with the
#: ``<details>`` closed and then all opened, where the first table starts, and the rendered
#: size of every image, inline SVG (outermost) and canvas once the images have loaded.
LAYOUT_JS = r"""
(async () => {
  const root = document.documentElement;
  const width = () => ({scrollWidth: root.scrollWidth, innerWidth: window.innerWidth});
  const closed = width();
  const first = document.querySelector('table');
  const firstTable = first ? first.getBoundingClientRect().top + window.scrollY : null;
  document.querySelectorAll('details').forEach(d => { d.open = true; });
  await Promise.all([...document.images].map(i => i.complete ? null :
      new Promise(r => { i.addEventListener('load', r); i.addEventListener('error', r); })));
  await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
  const box = e => { const b = e.getBoundingClientRect(); return [b.width, b.height]; };
  return {
    closed, open: width(), firstTable,
    images: [...document.images].map(i => ({src: (i.currentSrc || i.src).slice(0, 200),
                                            natural: [i.naturalWidth, i.naturalHeight],
                                            box: box(i)})),
    svgs: [...document.querySelectorAll('svg')].filter(s => !s.parentElement.closest('svg'))
             .map(s => ({id: s.id || s.getAttribute('class') || '', box: box(s)})),
    canvases: [...document.querySelectorAll('canvas')].map(c => ({box: box(c)})),
  };
})()
"""
_CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser")


def find_chromium() -> str | None:
    """Path of an installed Chromium, or None."""
    for name in _CANDIDATES:
        path = (
            shutil.which(name)
            if not os.path.isabs(name)
            else (name if os.access(name, os.X_OK) else None)
        )
        if path:
            return path
    return None


def find_or_install_chromium(*, verbose: bool = True) -> tuple[str | None, str]:
    """``(path, reason)``: Chromium's path, installing Debian's package when root.

    Runs ``apt-get update && apt-get install -y chromium`` (progress printed) only when Chromium
    is missing, ``apt-get`` exists and we are root.  Returns ``(None, reason)`` when it cannot be
    had, for ``pytest.skip(reason)``.
    """
    path = find_chromium()
    if path:
        return path, ""
    if os.environ.get("BIPED_ZMP_NO_INSTALL"):
        return None, "chromium is not installed and BIPED_ZMP_NO_INSTALL is set"
    if shutil.which("apt-get") is None:
        return None, "chromium is not installed and apt-get is not available"
    if os.geteuid() != 0:
        return None, (
            "chromium is not installed and installing it needs root: "
            "run `sudo apt-get install -y chromium`"
        )
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "chromium"]):
        if verbose:
            print("browser.py: running", " ".join(cmd), flush=True)
        t0 = time.perf_counter()
        result = subprocess.run(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=900
        )
        if verbose:
            print(
                f"browser.py: {' '.join(cmd[:2])} exit {result.returncode} "
                f"({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        if result.returncode != 0:
            tail = "\n".join(result.stdout.splitlines()[-5:])
            return None, f"`{' '.join(cmd)}` failed (exit {result.returncode}): {tail}"
    path = find_chromium()
    return (path, "") if path else (None, "apt-get installed chromium but it is not on PATH")


def _url(url_or_path) -> str:
    s = str(url_or_path)
    if "://" in s or s.startswith(("about:", "data:")):
        return s
    return Path(s).resolve().as_uri()


@dataclass
class PageResult:
    """What a page did while loading and settling."""

    png_path: Path
    errors: list = field(default_factory=list)  # console errors and uncaught exceptions
    console: list = field(default_factory=list)  # every console message, "level: text"
    requests: list = field(default_factory=list)  # every URL requested
    load_seconds: float = 0.0
    evaluated: object = None  # the value of ``evaluate``, when given

    @property
    def external_requests(self) -> list:
        """Requested URLs that are not ``file:``, ``data:``, ``blob:`` or ``about:``."""
        return [
            u
            for u in self.requests
            if not u.startswith(("file:", "data:", "blob:", "about:", "chrome"))
        ]


class _Pipe:
    """DevTools protocol over Chromium's --remote-debugging-pipe (fd 3 in, fd 4 out)."""

    def __init__(self, proc, write_fd, read_fd):
        self.proc, self.w, self.r = proc, write_fd, read_fd
        self.buffer = b""
        self.next_id = 0
        self.events = []

    def send(self, method, params=None, session=None):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.w, json.dumps(msg).encode() + b"\0")
        return self.next_id

    def _read(self, timeout):
        ready, _, _ = select.select([self.r], [], [], max(0.0, timeout))
        if not ready:
            return False
        chunk = os.read(self.r, 1 << 20)
        if not chunk:
            raise RuntimeError("chromium closed the DevTools pipe")
        self.buffer += chunk
        while b"\0" in self.buffer:
            raw, self.buffer = self.buffer.split(b"\0", 1)
            self.events.append(json.loads(raw))
        return True

    def pump(self, seconds):
        """Collect messages for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self._read(end - time.monotonic())

    def call(self, method, params=None, session=None, timeout=30.0):
        mid = self.send(method, params, session)
        end = time.monotonic() + timeout
        while True:
            for i, msg in enumerate(self.events):
                if msg.get("id") == mid:
                    self.events.pop(i)
                    if "error" in msg:
                        raise RuntimeError(f"DevTools {method}: {msg['error']}")
                    return msg.get("result", {})
            if time.monotonic() > end:
                raise TimeoutError(f"DevTools {method}: no answer in {timeout} s")
            self._read(end - time.monotonic())

    def wait_event(self, method, timeout):
        end = time.monotonic() + timeout
        while True:
            for msg in self.events:
                if msg.get("method") == method:
                    return msg
            if time.monotonic() > end:
                return None
            self._read(end - time.monotonic())


def _console_text(params):
    parts = []
    for arg in params.get("args", []):
        parts.append(str(arg.get("value", arg.get("description", arg.get("type")))))
    return " ".join(parts)


def render(
    url_or_path,
    png_path,
    *,
    chromium: str | None = None,
    settle_s: float = 3.0,
    timeout_s: float = 60.0,
    window_size=WINDOW_SIZE,
    extra_flags=(),
    full_page: bool = False,
    evaluate: str | None = None,
) -> PageResult:
    """Load a page in headless Chromium, let it run ``settle_s`` after load, screenshot it
    (the window, or with ``full_page`` the whole scrollable page).

    Returns a :class:`PageResult` with the console errors (``console.error``/``assert``,
    uncaught exceptions, browser log entries of level error) and every requested URL.
    ``evaluate``: a JavaScript expression (it may return a promise) run after the screenshot;
    its JSON value goes to ``PageResult.evaluated`` (e.g. :data:`LAYOUT_JS`).
    """
    chromium = chromium or find_chromium()
    if chromium is None:
        raise FileNotFoundError("chromium not found (see find_or_install_chromium)")
    png_path = Path(png_path)
    profile = tempfile.mkdtemp(prefix="biped_zmp_chromium_")
    to_chrome_r, to_chrome_w = os.pipe()
    from_chrome_r, from_chrome_w = os.pipe()
    # Chromium reads commands on fd 3 and writes answers on fd 4.  bash puts the pipe ends
    # there (a preexec_fn would run Python in the forked child of a process with threads,
    # e.g. a live Meshcat server, and lost the fds in practice).  The ends are first moved to
    # fds >= 100 so that the redirections cannot clash with them (dash allows only fds < 10).
    child_r = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD_CLOEXEC, 100)
    child_w = fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD_CLOEXEC, 100)
    for fd in (to_chrome_r, from_chrome_w):
        os.close(fd)
    cmd = [
        chromium,
        *CHROMIUM_FLAGS,
        f"--user-data-dir={profile}",
        "--remote-debugging-pipe",
        f"--window-size={window_size[0]},{window_size[1]}",
        "--hide-scrollbars",
        *extra_flags,
        "about:blank",
    ]
    launcher = f'exec "$0" "$@" 3<&{child_r} 4>&{child_w} {child_r}<&- {child_w}>&-'
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [shutil.which("bash") or "/bin/bash", "-c", launcher, *cmd],
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=log,
        pass_fds=(child_r, child_w),
    )
    os.close(child_r)
    os.close(child_w)
    pipe = _Pipe(proc, to_chrome_w, from_chrome_r)
    result = PageResult(png_path=png_path)
    try:
        try:
            targets = pipe.call("Target.getTargets", timeout=timeout_s)["targetInfos"]
        except (OSError, RuntimeError, TimeoutError) as error:
            proc.kill()
            proc.wait()
            log.seek(0)
            tail = log.read().decode(errors="replace").splitlines()[-15:]
            raise RuntimeError(
                f"chromium did not answer on the DevTools pipe ({error}); "
                f"exit {proc.returncode}; stderr:\n" + "\n".join(tail)
            ) from error
        page = next(t for t in targets if t["type"] == "page")
        session = pipe.call(
            "Target.attachToTarget", {"targetId": page["targetId"], "flatten": True}
        )["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            pipe.call(f"{domain}.enable", session=session)
        pipe.call(
            "Emulation.setDeviceMetricsOverride",
            {
                "width": window_size[0],
                "height": window_size[1],
                "deviceScaleFactor": 1,
                "mobile": False,
            },
            session=session,
        )
        t0 = time.monotonic()
        pipe.call("Page.navigate", {"url": _url(url_or_path)}, session=session)
        if pipe.wait_event("Page.loadEventFired", timeout_s) is None:
            result.errors.append(f"page did not finish loading in {timeout_s} s")
        result.load_seconds = time.monotonic() - t0
        pipe.pump(settle_s)
        shot_params = {"format": "png"}
        if full_page:
            size = pipe.call("Page.getLayoutMetrics", session=session)["cssContentSize"]
            shot_params.update(
                captureBeyondViewport=True,
                clip={"x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1},
            )
        shot = pipe.call("Page.captureScreenshot", shot_params, session=session, timeout=timeout_s)
        png_path.parent.mkdir(parents=True, exist_ok=True)
        png_path.write_bytes(base64.b64decode(shot["data"]))
        if evaluate:
            answer = pipe.call(
                "Runtime.evaluate",
                {"expression": evaluate, "awaitPromise": True, "returnByValue": True},
                session=session,
                timeout=timeout_s,
            )
            if "exceptionDetails" in answer:
                details = answer["exceptionDetails"]
                result.errors.append(
                    "evaluate: "
                    + str(details.get("exception", {}).get("description") or details.get("text"))
                )
            result.evaluated = answer.get("result", {}).get("value")
        for msg in pipe.events:
            method, params = msg.get("method"), msg.get("params", {})
            if method == "Runtime.consoleAPICalled":
                text = _console_text(params)
                result.console.append(f"{params.get('type')}: {text}")
                if params.get("type") in ("error", "assert"):
                    result.errors.append(f"console.{params.get('type')}: {text}")
            elif method == "Runtime.exceptionThrown":
                details = params.get("exceptionDetails", {})
                text = details.get("exception", {}).get("description") or details.get("text")
                result.errors.append(f"uncaught exception: {text}")
            elif method == "Log.entryAdded":
                entry = params.get("entry", {})
                result.console.append(
                    f"log {entry.get('level')} ({entry.get('source')}): {entry.get('text')}"
                )
                if entry.get("level") == "error":
                    result.errors.append(
                        f"log error ({entry.get('source')}): "
                        f"{entry.get('text')} {entry.get('url', '')}"
                    )
            elif method == "Network.requestWillBeSent":
                result.requests.append(params.get("request", {}).get("url", ""))
            elif method == "Network.loadingFailed":
                result.errors.append(f"request failed: {params.get('errorText')}")
        try:
            pipe.send("Browser.close")
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(to_chrome_w)
        os.close(from_chrome_r)
        log.close()
        shutil.rmtree(profile, ignore_errors=True)
    return result


def screenshot(
    url_or_path, png_path, *, chromium: str | None = None, timeout_s: float = 120.0
) -> tuple[Path, list]:
    """One-shot ``chromium --screenshot``; returns ``(png_path, console_error_lines)``.

    Console messages come from ``--enable-logging=stderr --v=0``, where every console level
    reads ``INFO:CONSOLE``: only uncaught exceptions (``"Uncaught``) and ``ERROR:CONSOLE`` lines
    are reported.  :func:`render` separates the levels properly.
    """
    chromium = chromium or find_chromium()
    if chromium is None:
        raise FileNotFoundError("chromium not found (see find_or_install_chromium)")
    png_path = Path(png_path).resolve()
    png_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="biped_zmp_chromium_") as profile:
        cmd = [
            chromium,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--screenshot={png_path}",
            f"--window-size={WINDOW_SIZE[0]},{WINDOW_SIZE[1]}",
            "--virtual-time-budget=5000",
            "--enable-logging=stderr",
            "--v=0",
            "--hide-scrollbars",
            _url(url_or_path),
        ]
        proc = subprocess.run(
            cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout_s
        )
    errors = [
        line
        for line in proc.stderr.splitlines()
        if "CONSOLE" in line and ('"Uncaught' in line or "ERROR:CONSOLE" in line)
    ]
    if not png_path.exists():
        errors.append(f"no screenshot written (exit {proc.returncode})")
    return png_path, errors


def image_stats(png_path) -> dict:
    """Distinct colours and pixel spread of a PNG (to tell a rendered page from a blank one)."""
    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(str(png_path))
    rgb = np.round(img[..., :3] * 255).astype(np.uint8).reshape(-1, 3)
    colours = np.unique(rgb, axis=0)
    modal_share = np.max(np.unique(rgb, axis=0, return_counts=True)[1]) / rgb.shape[0]
    return {
        "shape": img.shape,
        "distinct_colours": int(colours.shape[0]),
        "std": float(rgb.astype(float).std()),
        "modal_colour_share": float(modal_share),
    }


def is_blank(png_path, *, min_colours: int = 16, max_modal_share: float = 0.995) -> bool:
    """True when the image has almost no distinct colours or is nearly one uniform colour."""
    s = image_stats(png_path)
    return s["distinct_colours"] < min_colours or s["modal_colour_share"] > max_modal_share


def layout_problems(measure) -> list:
    """What :data:`LAYOUT_JS` found wrong: a document wider than the window (details closed or
    open), an image not loaded or drawn at zero size, an inline SVG of zero size.  (Canvases
    are only counted: a WebGL page keeps helper canvases hidden.)"""
    if not isinstance(measure, dict):
        return [f"no layout measurement ({measure!r})"]
    problems = []
    for state in ("closed", "open"):
        w = measure.get(state) or {}
        if w.get("scrollWidth", 0) > w.get("innerWidth", 0):
            problems.append(
                f"details {state}: page {w.get('scrollWidth')} px wide in a "
                f"{w.get('innerWidth')} px window"
            )
    for img in measure.get("images", []):
        if min(img["natural"]) <= 0 or min(img["box"]) <= 0:
            problems.append(f"image {img['src']}: natural {img['natural']}, drawn {img['box']}")
    for item in measure.get("svgs", []):
        if min(item["box"]) <= 0:
            problems.append(f"svg {item.get('id', '')}: drawn {item['box']}")
    return problems


def drawn_canvases(measure) -> int:
    """How many canvases :data:`LAYOUT_JS` found drawn at a non-zero size."""
    return sum(min(c["box"]) > 0 for c in (measure or {}).get("canvases", []))
