#!/usr/bin/env bash
# Regenerates validation/rom_report.md: the ROM on the paper's cases, its time-step and mode
# convergence, the root-offset and drag-variant studies, and the benchmark figures of this machine.
# Usage: scripts/validate_rom.sh   (from the repository root; takes well under a minute after the build)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=${CARGO_TARGET_DIR:-target}/release/flapfsi
out=validation/rom
rm -rf "$out"; mkdir -p "$out"
$bin paper --rom-only --out "$out/paper" > /dev/null
for f in 8 12; do
  $bin sweep cases/paper_${f}hz.toml --vary rom.time_step=1e-3,5e-4,2.5e-4,1.25e-4 \
      --set run.steady_tolerance=1e-7 --set run.max_beats=100 --out "$out/dt_${f}hz" > /dev/null
  $bin sweep cases/paper_${f}hz.toml --vary rom.modes=1,2,3 --set rom.time_step=2.5e-4 \
      --set run.steady_tolerance=1e-7 --set run.max_beats=100 --out "$out/modes_${f}hz" > /dev/null
done
$bin sweep cases/paper_10hz.toml --vary wing.root_offset=0:0.02:0.0025 --vary kinematics.frequency=8:12:1 \
    --plot peak_m,h1_m,h3_m --out "$out/offset" > /dev/null
$bin sweep cases/paper_10hz.toml --vary kinematics.frequency=6:14:0.25 --vary rom.drag=local,exact,global \
    --plot peak_m,h1_m,h3_m,lag_phase --out "$out/drag" > /dev/null
mkdir -p "$out/bench"; $bin bench --out "$out/bench" > "$out/bench/bench.txt"
python3 scripts/rom_report.py "$out" > validation/rom_report.md
# Keep the committed report small: the PNGs and tables, not the SVG twins or per-step histories.
find "$out" \( -name '*.svg' -o -name 'force_terms.csv' -o -name 'forces.csv' -o -name 'tip.csv' \) -delete
echo "wrote validation/rom_report.md"
