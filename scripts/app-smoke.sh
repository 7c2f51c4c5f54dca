#!/usr/bin/env bash
# The app in a real X window: start it under Xvfb on the example person,
# drag the front photo's nose tip with xdotool, take a screenshot, and
# check that the screenshot is not blank, that the window changed, and that
# the drag reached the document (the autosaved recovery file holds the
# moved point); then export the head through the typed-path prompt (no
# file dialog can open under a bare Xvfb) and check the GLB.
# Usage: scripts/app-smoke.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-$(mktemp -d)}
mkdir -p "$out"
state=$(mktemp -d)
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/xdg-$UID}
mkdir -p -m 700 "$XDG_RUNTIME_DIR"
# Xvfb picks a free display itself and writes its number to fd 3 once it
# accepts connections (its first start on a fresh machine can take seconds).
Xvfb -displayfd 3 -screen 0 1280x800x24 -nolisten tcp 3>"$out/display" >"$out/xvfb.log" 2>&1 &
xvfb=$!
app=
cleanup() {
  if [ -n "$app" ]; then kill "$app" 2>/dev/null || true; fi
  kill "$xvfb" 2>/dev/null || true
  rm -rf "$state"
}
trap cleanup EXIT
for _ in $(seq 120); do
  [ -s "$out/display" ] && break
  kill -0 "$xvfb" 2>/dev/null || break
  sleep 0.5
done
[ -s "$out/display" ] || { echo "app-smoke: Xvfb did not start"; cat "$out/xvfb.log"; exit 1; }
export DISPLAY=:$(head -n1 "$out/display")
xdotool getdisplaygeometry >/dev/null || { echo "app-smoke: cannot reach the X server on $DISPLAY"; cat "$out/xvfb.log"; exit 1; }
start_app() {
  XDG_STATE_HOME="$state" target/debug/face-app assets/examples/person-1/views.json >"$out/app.log" 2>&1 &
  app=$!
}
start_app
# Once (seen 2026-12-21, one run in four, the X server still answering
# xdotool), the app's first connection to Xvfb was refused: it gets one
# more start for that, and only for that.
retried=
for _ in $(seq 60); do
  xdotool search --name 'faceadapt$' >/dev/null 2>&1 && break
  if ! kill -0 "$app" 2>/dev/null; then
    if [ -z "$retried" ] && grep -q XOpenDisplayFailed "$out/app.log" && kill -0 "$xvfb" 2>/dev/null; then
      echo "app-smoke: the app could not open $DISPLAY; starting it once more"
      retried=1
      start_app
      continue
    fi
    echo "app-smoke: the app exited (DISPLAY=$DISPLAY)"; cat "$out/app.log" "$out/xvfb.log"; exit 1
  fi
  sleep 1
done
# Wait for the first frame (the photos upload, the software renderer starts).
spread() { convert "$1" -colorspace gray -format '%[fx:standard_deviation]' info:; }
for _ in $(seq 60); do
  import -window root "$out/before.png"
  awk -v s="$(spread "$out/before.png")" 'BEGIN { exit !(s > 0.05) }' && break
  sleep 1
done
# Then for the photos to load: while they do, a busy arc turns over each
# one, so two screenshots a second apart that match mean the window is idle
# (a drag while a loader thread has the CPU can reach egui as a click).
for _ in $(seq 90); do
  sleep 1
  import -window root "$out/idle.png"
  same=$(compare -metric AE "$out/before.png" "$out/idle.png" null: 2>&1 || true)
  mv "$out/idle.png" "$out/before.png"
  [ "${same%% *}" = 0 ] && break
done
echo "app-smoke: the window was idle after ${SECONDS}s"
# The nose tip of the example, where the app frames the marks in a
# 1280 x 800 window (the same layout as the kittest snapshot). Each step of
# the drag waits for the window to answer: a frame that comes late takes
# every event queued since as one, and a press and its release in one
# frame are a click, not a drag.
changed_from() { # FILE: whether the window differs from FILE by over 500 pixels
  import -window root "$out/now.png"
  local n
  n=$(compare -metric AE "$1" "$out/now.png" null: 2>&1 || true)
  awk -v c="${n%% *}" 'BEGIN { exit !(c + 0 > 500) }'
}
wait_change() { # FILE WHAT
  for _ in $(seq 60); do
    sleep 0.5
    changed_from "$1" && { mv "$out/now.png" "$out/$2.png"; return 0; }
  done
  echo "app-smoke: $2: the window did not answer in 30 s"
  cat "$out/app.log"
  exit 1
}
# Hovering a point shows its name.
xdotool mousemove 456 424
wait_change "$out/before.png" hover
xdotool mousedown 1 sleep 0.3
for dx in 4 8 12 16 20 24 28 32; do xdotool mousemove $((456 + dx)) $((424 + dx / 2)) sleep 0.1; done
# The point and the head follow the drag before the button is let go.
wait_change "$out/hover.png" dragging
xdotool mouseup 1
sleep 4 # the autosave waits 2 s between writes
import -window root "$out/app-window.png"
kill -0 "$app" 2>/dev/null || { echo "app-smoke: the app died during the drag"; cat "$out/app.log"; exit 1; }
spread=$(spread "$out/app-window.png")
changed=$(compare -metric AE "$out/before.png" "$out/app-window.png" null: 2>&1 || true)
recovery=$(ls "$state"/faceadapt/session-*.faceproj.json 2>/dev/null | head -n1 || true)
echo "app-smoke: screenshot grey spread $spread, $changed pixels changed by the drag"
awk -v s="$spread" 'BEGIN { exit !(s > 0.05) }' || { echo "app-smoke: the screenshot is blank"; exit 1; }
awk -v c="${changed%% *}" 'BEGIN { exit !(c + 0 > 500) }' || { echo "app-smoke: the drag changed nothing on screen"; cat "$out/app.log"; exit 1; }
[ -n "$recovery" ] && [ -f "$recovery" ] || { echo "app-smoke: no autosave after the drag"; exit 1; }
python3 - "$recovery" <<'PY'
import json, sys
rec = json.load(open(sys.argv[1]))["views"]["front"]["points"]["nose_tip"]
ex = json.load(open("assets/examples/person-1/views.json"))["front"]["points"]["nose_tip"]
dx, dy = rec[0] - ex[0], rec[1] - ex[1]
print(f"app-smoke: nose tip moved by ({dx:.1f}, {dy:.1f}) image px")
sys.exit(0 if dx > 5 and dy > 2 else 1)
PY
# Export as: the native dialog cannot open here, so the app asks for a path.
glb="$out/typed-head.glb"
# No window manager gives the window the keyboard: give it.
xdotool search --name 'faceadapt' windowfocus --sync 2>/dev/null || true
sleep 0.5
xdotool key ctrl+shift+e
sleep 3
import -window root "$out/prompt.png"
xdotool key ctrl+a
xdotool type --delay 20 "$glb"
xdotool key Return
for _ in $(seq 20); do [ -s "$glb" ] && break; sleep 0.5; done
import -window root "$out/exported.png"
[ -s "$glb" ] || { echo "app-smoke: the typed-path export wrote nothing ($out/prompt.png)"; cat "$out/app.log"; exit 1; }
head -c 4 "$glb" | grep -q glTF || { echo "app-smoke: $glb is not a GLB"; exit 1; }
echo "app-smoke: exported $(stat -c %s "$glb") bytes through the typed path"
echo "app-smoke: ok ($out/app-window.png)"
