#!/usr/bin/env bash
# `handopt view` in a real browser: installs Chromium from the Debian
# packages if absent, writes the bundled hand's view (planned grasps) and a
# simulated one (two grasps, with trajectories and the resistance), opens
# each headless, and checks through the page's test hook (#handopt-test)
# that it drew what the file holds with no console error, that a
# screenshot is not blank, and that playback reaches the last frame; then
# Firefox ESR (installed likewise, with Xvfb) plays the same page to its end.
# UPDATE_DOCS=1 copies the screenshot to docs/view.png (the README's).
set -euo pipefail
cd "$(dirname "$0")/../.."
if ! command -v chromium >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
export HANDOPT="${HANDOPT:-$PWD/target/debug/handopt}"
[ -x "$HANDOPT" ] || cargo build -q -p handopt-cli
out=target/view-test
rm -rf "$out" && mkdir -p "$out"
hand=hands/anthropomorphic16.toml
design=hands/designs/article_table3.toml
"$HANDOPT" view "$hand" --design "$design" --out "$out/plain.html"
"$HANDOPT" simulate "$hand" --design "$design" --grasp power --grasp pinch \
    --trajectory --resist --json > "$out/sim.json"
"$HANDOPT" view "$hand" --design "$design" --grasp power --grasp pinch \
    --sim "$out/sim.json" --out "$out/sim.html"
chrome() {
    # As root, without a GPU (SwiftShader's WebGL) and without the network.
    timeout 120 chromium --headless --no-sandbox --disable-gpu \
        --enable-unsafe-swiftshader --use-angle=swiftshader \
        --disable-quic --no-first-run --disable-background-networking \
        --disable-component-update --disable-sync \
        --user-data-dir="$(mktemp -d)" --window-size=1400,850 "$@" 2>>"$out/chromium.log"
}
page() { echo "file://$PWD/$out/$1"; }
chrome --virtual-time-budget=10000 --dump-dom "$(page plain.html)" > "$out/plain.dom"
chrome --virtual-time-budget=10000 --screenshot="$out/plain.png" "$(page plain.html)?grasp=power" >/dev/null
chrome --virtual-time-budget=10000 --dump-dom "$(page sim.html)" > "$out/sim.dom"
chrome --virtual-time-budget=60000 --dump-dom "$(page 'sim.html?play')" > "$out/play.dom"
chrome --virtual-time-budget=10000 --dump-dom "$(page 'sim.html?gws=sim')" > "$out/gws.dom"
chrome --virtual-time-budget=10000 --screenshot="$out/sim.png" "$(page sim.html)" >/dev/null
# Firefox (ESR, Debian's) plays the same page under Xvfb: it cannot dump
# its DOM, so the page also puts its hook in the window title (`?title`),
# read off the X server.
if ! command -v firefox-esr >/dev/null || ! command -v Xvfb >/dev/null || ! command -v xwininfo >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq firefox-esr xvfb x11-utils >/dev/null
fi
display=:$((90 + RANDOM % 9))
Xvfb "$display" -screen 0 1400x900x24 >/dev/null 2>&1 &
xvfb=$!
profile=$(mktemp -d)
echo 'user_pref("webgl.force-enabled", true);' > "$profile/user.js"
DISPLAY=$display timeout 120 firefox-esr --no-remote --profile "$profile" \
    "$(page 'sim.html?title&play')" >>"$out/firefox.log" 2>&1 &
firefox=$!
for _ in $(seq 1 90); do
    sleep 1
    title=$(DISPLAY=$display xwininfo -root -tree 2>/dev/null | grep -o 'handopt-test {.*}' | head -1 || true)
    [ -n "$title" ] && break
done
kill "$firefox" "$xvfb" 2>/dev/null || true
echo "${title#handopt-test }" > "$out/firefox.json"
python3 tests/view/check.py "$out"
if [ "${UPDATE_DOCS:-}" = 1 ]; then cp "$out/sim.png" docs/view.png; fi
echo "view: the browser test passed ($out)"
