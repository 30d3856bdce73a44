"""Makes the README's picture, docs/dashboard.png, from the demo that `make run` brings up: the service,
the demo data and the mock vehicles in a throw-away database; the dashboard in headless Chromium, signed in
with the demo's key, showing paper20 with sim-1 flying its plan. Run with `make screenshot`."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from playwright import sync_api

DOCS = Path(__file__).resolve().parent
CHROMIUM = "/usr/bin/chromium"
LINE = "paper20 (demo)"
FLY_S = 12.0  # how long sim-1 flies before the picture is taken


def start_demo(database: Path) -> tuple[subprocess.Popen[str], str, str]:
    """`towerpatrol run` on a free port; the dashboard's URL and the dispatcher key it prints."""
    env = os.environ | {"TOWERPATROL_DATABASE_URL": f"sqlite:///{database}"}
    run = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "run", "--port", "0", "--speedup", "20"],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    assert run.stdout is not None
    url = key = ""
    for line in run.stdout:
        if m := re.match(r"dashboard: (\S+)", line):
            url = m.group(1)
        if m := re.match(r"dispatcher key: (\S+)", line):
            key = m.group(1)
            break
    if not (url and key):
        run.wait()
        raise SystemExit(f"towerpatrol run ended with status {run.returncode} before it was ready")
    return run, url, key


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        run, url, key = start_demo(Path(tmp) / "towerpatrol.db")
        try:
            with sync_api.sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox"])
                page = browser.new_page(viewport={"width": 1600, "height": 960})
                page.goto(url)
                page.fill("#key-input", key)
                page.click("#login-btn")
                page.wait_for_selector("#console", state="visible")
                page.click(f'.line-item:has-text("{LINE}")')
                page.wait_for_function("document.querySelector('#plan-title').textContent.startsWith('Plan')")
                page.select_option("#vehicle", label="sim-1")
                page.click("#upload-btn")
                page.click("#confirm-ok")
                page.wait_for_function(
                    "document.querySelector('#dispatch-position').textContent.startsWith('in air')",
                    timeout=60_000,
                )
                time.sleep(FLY_S)
                page.screenshot(path=str(DOCS / "dashboard.png"))
                browser.close()
        finally:
            os.killpg(run.pid, signal.SIGINT)
            run.wait(30)
    print(f"wrote {DOCS / 'dashboard.png'}")


if __name__ == "__main__":
    main()
