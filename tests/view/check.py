"""The checks of tests/view/run.sh: what each page's test hook reports
against the data the page holds, and that its screenshots are not blank.
Python's standard library only (the PNG is decoded with zlib)."""
import json
import re
import struct
import sys
import zlib
from pathlib import Path

out = Path(sys.argv[1])


def hook(dom_file):
    dom = (out / dom_file).read_text()
    m = re.search(r'<pre id="handopt-test"[^>]*>(.*?)</pre>', dom, re.S)
    assert m and m.group(1).strip(), f"{dom_file}: the page never reported (no test hook)"
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def data(page):
    html = (out / page).read_text()
    m = re.search(r'<script type="application/json" id="handopt-data">(.*?)</script>', html, re.S)
    return json.loads(m.group(1))


def expect(t, d, dom):
    g = d["grasps"][0]
    assert t["ready"], dom
    assert t["errors"] == [], f"{dom}: console errors {t['errors']}"
    assert t["schema"] == d["schema"] == "handopt-view/1"
    assert t["grasp"] == g["name"], dom
    assert t["grasps"] == len(d["grasps"]), dom
    assert t["links"] == len(g["links"]), (dom, t["links"], len(g["links"]))
    assert t["contacts"] == len(g["contacts"]), dom
    assert t["objects"] == 1, dom
    frames = sum(len(p["frames"]) for p in g["sim"]["phases"]) if g["sim"] else 0
    assert t["frames"] == frames, (dom, t["frames"], frames)
    return frames


def expect_gws(t, d, dom, simulated):
    """The wrench space drawn: the planned one's primitive wrenches, or (with
    ?gws=sim, at the last frame) the last phase's force-weighted ones."""
    g = d["grasps"][0]
    if simulated:
        last = g["sim"]["phases"][-1]
        assert t["gws"] == last["name"], (dom, t["gws"])
        assert t["gws_points"] == len(last["gws_force"]) == len(last["gws_torque"]), (dom, t["gws_points"])
    else:
        assert t["gws"] == "planned", (dom, t["gws"])
        assert t["gws_points"] == len(g["gws_force"]) > 0, (dom, t["gws_points"])


def png_pixels(path):
    """(width, height, rows of RGB(A) bytes) of an 8-bit PNG."""
    b = path.read_bytes()
    assert b[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, w = 8, b"", None
    while pos < len(b):
        n, kind = struct.unpack(">I4s", b[pos:pos + 8])
        body = b[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and colour in (2, 6), (depth, colour)
            bpp = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw, stride, rows, prev = zlib.decompress(idat), w * bpp, [], bytearray(w * bpp)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            c = prev[i - bpp] if i >= bpp else 0
            up = prev[i]
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + up) & 255
            elif f == 3:
                line[i] = (line[i] + (a + up) // 2) & 255
            elif f == 4:
                p = a + up - c
                pa, pb, pc = abs(p - a), abs(p - up), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else up if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return w, h, bpp, rows


def not_blank(name):
    """The 3-D scene's part of the screenshot (between the panels) is drawn:
    many colours, and most of it not the background."""
    w, h, bpp, rows = png_pixels(out / name)
    colours, drawn, seen = set(), 0, 0
    for y in range(40, h - 80, 4):
        row = rows[y]
        for x in range(260, w - 320, 4):
            px = row[x * bpp:x * bpp + 3]
            colours.add(px)
            seen += 1
            drawn += px != b"\xff\xff\xff"
    assert len(colours) > 200, f"{name}: {len(colours)} colours"
    assert drawn > 0.05 * seen, f"{name}: {drawn} of {seen} pixels drawn"
    return len(colours), drawn / seen


plain, sim = data("plain.html"), data("sim.html")
expect(hook("plain.dom"), plain, "plain.dom")
n = expect(hook("sim.dom"), sim, "sim.dom")
assert n > 2, f"the simulated grasp has {n} frames: no trajectory"
expect_gws(hook("sim.dom"), sim, "sim.dom", simulated=False)
gws = hook("gws.dom")
expect(gws, sim, "gws.dom")
expect_gws(gws, sim, "gws.dom", simulated=True)
assert gws["gws_points"] > 0, "the power grasp's release has contacts: its wrench space has points"
# Its force parts: each contact's cone edges scaled by the engine's normal
# force, f_n √(1 + μ²) long (μ 0.8 here), contact by contact.
run = json.loads((out / "sim.json").read_text())["results"][0]
release = sim["grasps"][0]["sim"]["phases"][-1]
edges = len(release["gws_force"]) // len(run["release"]["contacts"])
for i, c in enumerate(run["release"]["contacts"]):
    want = c["normal_force"] * (1 + run["mu"] ** 2) ** 0.5
    for e in release["gws_force"][edges * i : edges * (i + 1)]:
        assert abs(sum(x * x for x in e) ** 0.5 - want) < 1e-5, (c["link"], e, want)
play = hook("play.dom")
expect(play, sim, "play.dom")
assert play["at_last_frame"] and play["frame"] == n - 1, play
assert play["played"] >= n - 1, f"played {play['played']} of {n} frames"
firefox = (out / "firefox.json").read_text().strip()
assert firefox, "Firefox never reported (firefox.log)"
firefox = json.loads(firefox)
expect(firefox, sim, "firefox.json")
assert firefox["at_last_frame"] and firefox["played"] >= n - 1, firefox
for shot in ("plain.png", "sim.png"):
    c, f = not_blank(shot)
    print(f"{shot}: {c} colours, {f:.0%} of the scene drawn")
print(f"hooks: {plain['grasps'][0]['name']} {len(plain['grasps'][0]['links'])} links; played {play['played']} steps to frame {n} in Chromium, {firefox['played']} in Firefox")
