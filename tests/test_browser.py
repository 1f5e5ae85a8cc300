"""The offline replay, proven in a real browser: ``animation.html`` of a simulated lift is
opened in headless Chromium with the network off, paused at two times of the motion by the
URL's ``#t=`` (so the screenshots do not depend on when the browser gets to take them), and
the body must be drawn in both and have moved (stood up) between them.

Chromium: Debian's ``chromium-headless-shell`` (or ``chromium``), software WebGL through
SwiftShader. ``.ci/run`` installs it and sets ``CI``; in CI a missing browser fails the
test, elsewhere it skips.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest
from matplotlib.image import imread

from mmh_drake.cli.main import main

BROWSERS = ("chromium-headless-shell", "chromium")
#: Times of the motion (s) of the two screenshots: early in the lift (bent over the box) and
#: late (standing, box raised). The default lift lasts 1.91 s.
EARLY_S, LATE_S = 0.3, 1.2
#: Virtual time (ms) Chromium gives the page before its screenshot: loading only, as the
#: recording is paused at the URL's time.
LOAD_BUDGET_MS = 3000
WINDOW = (800, 600)


def browser() -> str:
    found = os.environ.get("MMH_CHROMIUM") or next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)
    if found is None:
        if os.environ.get("CI"):
            pytest.fail(f"no headless Chromium ({' or '.join(BROWSERS)}) in CI: .ci/run must install it")
        pytest.skip("no headless Chromium installed (apt-get install chromium-headless-shell)")
    return found


def screenshot(exe: str, html, png, fragment: str = "", budget_ms: int = LOAD_BUDGET_MS) -> np.ndarray:
    cmd = [exe, "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
           f"--window-size={WINDOW[0]},{WINDOW[1]}", "--hide-scrollbars",
           # Network off: no proxy reachable, no name resolves; the file must need neither.
           "--proxy-server=http://127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
           f"--virtual-time-budget={budget_ms}", f"--screenshot={png}", html.resolve().as_uri() + fragment]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and png.is_file(), proc.stderr[-2000:]
    return imread(png)[..., :3]  # floats 0..1, (rows, columns, RGB)


def body_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of saturated colour: the body's shirt, trousers' highlights, skin and the box.
    Meshcat's background, floor grid and the grey platform are all unsaturated."""
    return img.max(axis=2) - img.min(axis=2) > 0.25


def shirt_rows(img: np.ndarray) -> np.ndarray:
    """Row indices of the blue of the trunk and upper arms (blue well above red)."""
    return np.nonzero((img[..., 2] - img[..., 0] > 0.3) & (img[..., 2] > 0.5))[0]


def test_animation_html_draws_the_body_and_it_moves(tmp_path):
    exe = browser()
    out = tmp_path / "sim"
    assert main(["simulate", "default", "--frames", "30", "--out", str(out)]) == 0
    html = out / "animation.html"
    text = html.read_text()
    assert '<script src="http' not in text and "<link rel=\"stylesheet\" href=\"http" not in text
    early = screenshot(exe, html, tmp_path / "early.png", f"#t={EARLY_S}")
    late = screenshot(exe, html, tmp_path / "late.png", f"#t={LATE_S}")
    playing = screenshot(exe, html, tmp_path / "playing.png")  # no #t=: the recording plays
    assert early.shape == late.shape == playing.shape == (WINDOW[1], WINDOW[0], 3)

    # Drawn: a figure-sized patch of colour (the body is about 250 px tall at this camera),
    # not an empty or failed WebGL canvas.
    for img in (early, late, playing):
        assert body_mask(img).sum() > 3000
        assert len(shirt_rows(img)) > 1000
    # Moved: in the figure's region (the union of both masks' bounding boxes) many pixels
    # changed, and the trunk rose: its blue centroid moved up by more than 30 px as the
    # worker stood from the stoop over the box.
    both = body_mask(early) | body_mask(late)
    rows, cols = np.nonzero(both)
    region = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    changed = np.abs(early[region] - late[region]).max(axis=2) > 0.1
    assert changed.mean() > 0.05
    assert shirt_rows(early).mean() - shirt_rows(late).mean() > 30
