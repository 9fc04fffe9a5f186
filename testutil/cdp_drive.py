#!/usr/bin/env python3
"""Drives the VMS viewer page in headless Chromium over the Chrome DevTools protocol (the
`--remote-debugging-pipe` transport: NUL-separated JSON on fds 3 and 4, no extra packages).

Usage: cdp_drive.py CHROMIUM URL OUTDIR [--live] -- CHROMIUM_FLAGS...

The flags are those of `vms_testutil::browser::HEADLESS_FLAGS` (the Rust helper
`vms_testutil::browser::cdp_drive` passes them), so that both ways of starting Chromium agree.

With --live (a job followed live: the stream never ends), it waits for frames and prints the
page's title line, the actor selector's entries and the frames received, twice, 3 s apart.
Otherwise it loads URL, waits for frames, then: two screenshots a second apart while playing (the frame
counter advances, the picture changes), pause and seek to frame 60 (two screenshots 0.7 s apart: nothing moves),
scrub with the range input to frame 20. Prints one JSON object of what it read; the
screenshots go to OUTDIR (playing.png, playing_later.png, paused.png, paused_later.png)."""

import base64
import json
import os
import subprocess
import sys
import tempfile
import time


class Browser:
    def __init__(self, chromium, profile, flags):
        to_chrome_r, self.to_chrome = os.pipe()
        self.from_chrome, from_chrome_w = os.pipe()

        def fds():
            os.dup2(to_chrome_r, 3)
            os.dup2(from_chrome_w, 4)

        self.proc = subprocess.Popen(
            [
                chromium,
                *flags,
                f"--user-data-dir={profile}",
                "--remote-debugging-pipe",
                "about:blank",
            ],
            preexec_fn=fds,
            pass_fds=(3, 4),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self.buf = b""
        self.next_id = 0
        self.session = None

    def send(self, method, params=None, session=True):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self.to_chrome, json.dumps(msg).encode() + b"\0")
        while True:
            reply = self.read()
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def read(self):
        while b"\0" not in self.buf:
            chunk = os.read(self.from_chrome, 1 << 16)
            if not chunk:
                raise RuntimeError("chromium closed the pipe")
            self.buf += chunk
        msg, self.buf = self.buf.split(b"\0", 1)
        return json.loads(msg)

    def attach(self):
        targets = self.send("Target.getTargets", session=False)["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.send(
            "Target.attachToTarget", {"targetId": page["targetId"], "flatten": True}, session=False
        )["sessionId"]

    def eval(self, expr):
        r = self.send("Runtime.evaluate", {"expression": expr, "returnByValue": True})
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def screenshot(self, path):
        data = self.send("Page.captureScreenshot", {"format": "png"})["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))

    def close(self):
        try:
            self.send("Browser.close", session=False)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def wait_for(b, expr, timeout=60.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        v = b.eval(expr)
        if v:
            return v
        time.sleep(0.1)
    raise RuntimeError(f"timed out waiting for {expr}: {b.eval('document.body.innerText')}")


def live(b):
    wait_for(b, "window.vms && vms.frames > 10 && vms.frame >= 0")
    r = {
        "overlay": b.eval("document.getElementById('overlay').textContent"),
        "actors": b.eval("[...document.querySelectorAll('#clip option')].map(o => o.textContent)"),
        "frames_a": b.eval("vms.frames"),
    }
    time.sleep(3.0)
    r["frames_b"] = b.eval("vms.frames")
    r["error"] = b.eval("vms.error")
    print(json.dumps(r))


def main():
    chromium, url, out = sys.argv[1:4]
    rest = sys.argv[4:]
    split = rest.index("--") if "--" in rest else len(rest)
    options, flags = rest[:split], rest[split + 1 :]
    with tempfile.TemporaryDirectory() as profile:
        b = Browser(chromium, profile, flags)
        try:
            b.attach()
            b.send("Page.enable")
            b.send("Page.navigate", {"url": url})
            if "--live" in options:
                return live(b)
            wait_for(b, "window.vms && vms.frames > 80 && vms.frame >= 0")
            r = {}
            r["frame_a"] = b.eval("vms.frame")
            r["counter_a"] = b.eval("document.getElementById('counter').textContent")
            b.screenshot(os.path.join(out, "playing.png"))
            time.sleep(1.0)
            r["frame_b"] = b.eval("vms.frame")
            r["counter_b"] = b.eval("document.getElementById('counter').textContent")
            b.screenshot(os.path.join(out, "playing_later.png"))
            b.eval("vms.pause(); vms.seek(60); true")
            time.sleep(0.3)
            r["paused_frame"] = b.eval("vms.frame")
            r["counter_paused"] = b.eval("document.getElementById('counter').textContent")
            r["overlay_paused"] = b.eval("document.getElementById('overlay').textContent")
            b.screenshot(os.path.join(out, "paused.png"))
            time.sleep(0.7)
            r["paused_frame_later"] = b.eval("vms.frame")
            b.screenshot(os.path.join(out, "paused_later.png"))
            b.eval(
                "const s = document.getElementById('scrub'); s.value = '20';"
                " s.dispatchEvent(new Event('input')); true"
            )
            r["scrub_frame"] = b.eval("vms.frame")
            r["error"] = b.eval("vms.error")
            print(json.dumps(r))
        finally:
            b.close()


if __name__ == "__main__":
    main()
