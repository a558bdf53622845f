#!/usr/bin/env bash
# Makes the README's screenshots: records the scenarios headless (`dem run … --save`), then opens
# each recording in the embedded viewer (`dem view FILE.rrd`) on a virtual display (Xvfb with
# Composite, software Vulkan) and captures the window. Rerunnable; every image is checked not to
# be blank. Needs: apt-get install -y xvfb xauth mesa-vulkan-drivers libvulkan1 (and the
# viewer's build needs pkg-config libudev-dev). About 10 minutes on 2 cores once built.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/dem-target}"
.ci/setup --window
cargo build --release
dem="$CARGO_TARGET_DIR/release/dem"
out=out/screenshots
mkdir -p "$out"

display=:98
Xvfb $display -screen 0 1600x1000x24 -extension Composite -nolisten tcp >"$out/xvfb.log" 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
sleep 2

record() { # scenario name colour [extra args]
  local scenario=$1 name=$2 colour=$3
  shift 3
  if [ ! -s "$out/$name/final.csv" ]; then
    "$dem" run "$scenario" --out "$out/$name" --save "$out/$name.rrd" --colour "$colour" "$@"
  fi
}
shot() { # recording png seconds
  DISPLAY=$display "$dem" view "$out/$1.rrd" --screenshot "screenshots/$2.png" --screenshot-after "$3"
}

# The biaxial box near the peak stress and in critical-state flow (15 %): the shear band shows in
# the local shear strain of the coarse-grained displacement field.
record scenarios/biaxial-peak.toml biaxial-peak shear-strain --prep-cache "$out/preparations"
record scenarios/biaxial.toml biaxial shear-strain --prep-cache "$out/preparations"
# Force chains: a cohesive packing settled under gravity (tensile contacts blue) and the
# cohesionless isotropic compression.
record scenarios/cohesive-settling.toml cohesive coordination
record scenarios/compression.toml cohesionless non-affine

shot biaxial-peak biaxial-peak 40
shot biaxial biaxial-critical-state 60
shot cohesive force-chains-cohesive 25
shot cohesionless force-chains-cohesionless 25

# The debugger itself: the control panel beside the live viewer on the default scenario.
DISPLAY=$display "$dem" view scenarios/biaxial.toml --prep-cache "$out/preparations" \
  --screenshot screenshots/debugger.png --screenshot-after 60

python3 .ci/check_screenshot.py screenshots/*.png
