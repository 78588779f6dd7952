#!/usr/bin/env python3
"""Soak benchmark of the stream path (docs/performance.md, "Soak"): streams N raw 16-bit frames
(a moving synthetic scene with sensor-like noise) through `ten enhance --raw WxH:gray16le - -o -`,
reads the enhanced frames as they come, and every 100 frames records the process's resident
memory (VmRSS) and the mean time per frame of the last 100. Prints a table and checks the two
claims: resident memory grows at most 10 % from frame 200 to the end, and per-frame time shows no
upward trend: the least-squares slope over the windows after the first is an upward trend when it
is both significant (t >= 2: on these shared machines single windows swing by 15 %) and at least
5 % of the mean per-frame time per 1,000 frames. Exits 1 when either claim fails. A benchmark,
not a test: CI does not run it.

    python3 scripts/soak.py [--frames 2000] [--size 160x128] [--ten target/release/ten] [--json OUT]
"""
import argparse
import json
import os
import random
import struct
import subprocess
import sys
import threading
import time


def frame(w, h, k, rng):
    """A 16-bit frame: a warm blob moving over a gradient, plus noise of about 20 counts."""
    cx, cy = (k * 3) % w, (k * 2) % h
    vals = []
    for y in range(h):
        for x in range(w):
            d2 = (x - cx) ** 2 + (y - cy) ** 2
            v = 20000 + 40 * x + 25 * y + (6000 if d2 < 100 else 0) + int(rng.gauss(0, 20))
            vals.append(min(65535, max(0, v)))
    return struct.pack(f"<{w * h}H", *vals)


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--size", default="160x128")
    ap.add_argument("--scale", type=int, default=2)
    ap.add_argument("--ten", default="target/release/ten")
    ap.add_argument("--json")
    a = ap.parse_args()
    w, h = map(int, a.size.split("x"))
    rng = random.Random(1)
    # A few distinct frames, cycled: generating each in Python would be the bottleneck.
    frames = [frame(w, h, k, rng) for k in range(25)]
    out_bytes = w * a.scale * h * a.scale * 2
    p = subprocess.Popen(
        [a.ten, "enhance", "--raw", f"{w}x{h}:gray16le", "-", "-o", "-", "--scale", str(a.scale), "--quiet", "--tune", "off"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    def feed():
        try:
            for k in range(a.frames):
                p.stdin.write(frames[k % len(frames)])
            p.stdin.close()
        except BrokenPipeError:
            pass

    threading.Thread(target=feed, daemon=True).start()
    rows, t_last, t0 = [], time.monotonic(), time.monotonic()
    for k in range(1, a.frames + 1):
        got = 0
        while got < out_bytes:
            chunk = p.stdout.read(out_bytes - got)
            if not chunk:
                sys.exit(f"soak: ten ended after {k - 1} frames: {p.stderr.read().decode()[-500:]}")
            got += len(chunk)
        if k % 100 == 0:
            now = time.monotonic()
            rows.append({"frame": k, "rss_mib": rss_kib(p.pid) / 1024, "ms_per_frame": (now - t_last) * 10})
            t_last = now
    p.wait()
    if p.returncode != 0:
        sys.exit(f"soak: ten exited {p.returncode}: {p.stderr.read().decode()[-500:]}")
    print(f"{'frame':>6} {'RSS MiB':>9} {'ms/frame':>9}")
    for r in rows:
        print(f"{r['frame']:>6} {r['rss_mib']:>9.1f} {r['ms_per_frame']:>9.2f}")
    base = next(r for r in rows if r["frame"] == 200)["rss_mib"]
    growth = rows[-1]["rss_mib"] / base - 1
    ts = [(r["frame"], r["ms_per_frame"]) for r in rows[1:]]
    mx = sum(f for f, _ in ts) / len(ts)
    my = sum(t for _, t in ts) / len(ts)
    sxx = sum((f - mx) ** 2 for f, _ in ts)
    slope = sum((f - mx) * (t - my) for f, t in ts) / sxx
    resid = [t - (my + slope * (f - mx)) for f, t in ts]
    se = (sum(r * r for r in resid) / max(1, len(ts) - 2) / sxx) ** 0.5
    t_stat = slope / se if se > 0 else 0.0
    trend = slope * 1000 / my
    total = time.monotonic() - t0
    print(f"{a.frames} frames {w}x{h} -> {w * a.scale}x{h * a.scale} in {total:.1f} s; RSS growth from frame 200: {100 * growth:+.1f} %;"
          f" time trend {100 * trend:+.1f} % per 1,000 frames (t = {t_stat:.2f})")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"frames": a.frames, "size": a.size, "scale": a.scale, "rows": rows, "rss_growth": growth, "time_trend_per_1000": trend, "trend_t": t_stat}, f, indent=1)
    rising = t_stat >= 2 and trend >= 0.05
    ok = growth <= 0.10 and not rising
    print("soak: " + ("within both limits" if ok else "OUT OF LIMITS (memory growth <= 10 %; no significant rise of 5 % or more per 1,000 frames)"))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
