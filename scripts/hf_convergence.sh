#!/usr/bin/env bash
# Convergence study behind the high-fidelity paper numbers (issue 6 acceptance): the FE + quasi-steady
# panel model at the calibrated root offset, one refinement at a time (time step, mesh, lattice, coupling
# tolerance), each changing the peak tip deflection by less than 2 % to count as converged.
#
#   scripts/hf_convergence.sh [--uvlm] [FREQ_HZ ...]      (default: 12 8)
#
# Writes results/hf_convergence/<freq>/<run>/ (one flapfsi output folder per run) and
# validation/hf_convergence.md (the table, regenerated from the runs' summary.json files). With --uvlm the
# same study of the FE + UVLM model (same offset; the lattice refinement is 16 x 8 -> 24 x 12, the UVLM's
# cost growing too fast for 32 x 16): results/hf_convergence_uvlm/, validation/hf_convergence_uvlm.md. Runs that
# already have a summary.json are not repeated; delete the folder to redo one. Each run is single-threaded
# (RAYON_NUM_THREADS=1) so two can share the 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."
model=quasi-steady
root=results/hf_convergence
report=validation/hf_convergence.md
lattice="lattice_32x16|fluid.panels=[32, 16]"
if [ "${1:-}" = "--uvlm" ]; then
  shift
  model=uvlm root=results/hf_convergence_uvlm report=validation/hf_convergence_uvlm.md
  lattice="lattice_24x12|fluid.panels=[24, 12]"
fi
freqs=("$@")
[ ${#freqs[@]} -eq 0 ] && freqs=(12 8)
cargo build --release --quiet
bin=${CARGO_TARGET_DIR:-target}/release/flapfsi
offset=0.0192   # m, calibrated at 8 Hz (validation/hf_paper.md)
beats=4
[ "$model" = uvlm ] && beats=6   # the coupled UVLM response repeats only to a few % per beat: average beats 3-6
common=(--set fluid.model=$model --set wing.root_offset=$offset --set run.beats=$beats --set run.auto_extend=false)

# name|overrides (space separated --set values)
runs=(
  "base|"
  "dt_half|hf.time_step=5e-4"
  "mesh_80x32x1|hf.elements=[80, 32, 1]"
  "mesh_40x16x4|hf.elements=[40, 16, 4]"
  "$lattice"
  "tol_1e-5|fsi.tolerance=1e-5"
)
# RUNS="base dt_half ..." restricts the study to those runs (machine time)
if [ -n "${RUNS:-}" ]; then
  sel=()
  for r in "${runs[@]}"; do [[ " $RUNS " == *" ${r%%|*} "* ]] && sel+=("$r"); done
  runs=("${sel[@]}")
fi

run_one() {
  local f=$1 name=$2 sets=$3 out="$root/$1/$2"
  if [ -f "$out/summary.json" ]; then return 0; fi
  local args=()
  if [ -n "$sets" ]; then
    IFS=';' read -ra parts <<<"$sets"
    for p in "${parts[@]}"; do args+=(--set "$p"); done
  fi
  mkdir -p "$out"
  echo "[$(date -u +%H:%M:%S)] $f Hz $name ${args[*]:-}" >&2
  RAYON_NUM_THREADS=1 "$bin" hf "cases/paper_${f}hz.toml" --out "$out" "${common[@]}" "${args[@]}" \
    >"$out.log" 2>&1 || echo "run $f Hz $name failed (see $out.log)" >&2
}

for f in "${freqs[@]}"; do
  for r in "${runs[@]}"; do
    run_one "$f" "${r%%|*}" "${r#*|}"
  done
done

python3 - "$offset" "$beats" "$model" "$root" "$report" <<'EOF'
import json, os, sys, datetime
offset, beats, model, root, report = float(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
fluid = "UVLM" if model == "uvlm" else "quasi-steady panel"
names = [("base", "—"), ("dt_half", "Δt 1 ms → 0.5 ms"), ("mesh_80x32x1", "mesh [40,16,1] → [80,32,1]"),
         ("mesh_40x16x4", "mesh [40,16,1] → [40,16,4] (the paper's)"), ("lattice_32x16", "lattice 16×8 → 32×16"), ("lattice_24x12", "lattice 16×8 → 24×12"),
         ("tol_1e-5", "coupling tolerance 1e-4 → 1e-5")]
flag = " --uvlm" if model == "uvlm" else ""
lines = [f"# Convergence of the high-fidelity (FE + {fluid}) peaks (issue 6 acceptance)", "",
         f"Regenerate: `scripts/hf_convergence.sh{flag}` (runs only what is missing under `{root}/`).",
         f"Generated {datetime.datetime.utcnow():%Y-%m-%d %H:%M} UTC on the 2-core machine.", "",
         f"Case: `cases/paper_<f>hz.toml` with `fluid.model = \"{model}\"`, `wing.root_offset = {offset*1e3:.1f} mm` "
         "(calibrated at 8 Hz, validation/hf_paper.md), "
         f"{beats} beats from the rigid-motion start, the last analysed; base resolution `[40, 16, 1]` mesh, 16 × 8 panels, "
         "Δt = 1 ms, HHT(−0.05), IQN-ILS at `fsi.tolerance = 1e-4`. One refinement per row; criterion: the peak "
         "changes by less than 2 % (the issue's tolerance)."
         + (" The coupled UVLM response repeats only to a few per cent from beat to beat (wake encounters), so "
            "the criterion is applied to the **mean of the per-beat peaks of beats 3–6** (± half their range; a "
            "beat's peak is its largest |W_tip| sample); the last beat's peak (mean of the up- and downstroke "
            "extremes of its Fourier fit, `tip.peak_m`) is listed too." if model == "uvlm" else ""), ""]

def beat_peaks(d, f):
    import csv
    rows = list(csv.DictReader(open(os.path.join(d, "tip.csv"))))
    t = [float(r["t"]) for r in rows]; w = [float(r["w_tip"]) for r in rows]
    n = int(round(1.0 / f / (t[1] - t[0])))
    return [max(abs(x) for x in w[b * n + 1:(b + 1) * n + 1]) for b in range(len(w) // n)]

for f in sorted(os.listdir(root), key=lambda s: -float(s)) if os.path.isdir(root) else []:
    lines += [f"## {f} Hz", "", f"| refinement | peak (cm) | change | mean peak beats 3–{beats} (cm) | change | H1 (cm) | H3 (cm) | last-beat change | s per beat | within 2 % |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    mbase = None
    base = None
    for key, label in names:
        p = os.path.join(root, f, key, "summary.json")
        if not os.path.exists(p):
            if key.startswith("lattice") and not os.path.isdir(os.path.join(root, f, key)):
                continue
            lines.append(f"| {label} | (not run / failed) | | | | | | | | |")
            continue
        s = json.load(open(p))
        peak, h = s["tip"]["peak_m"], s["tip"]["harmonics_m"]
        if key == "base":
            base = peak
        ch = (peak / base - 1) * 100 if base else float("nan")
        bp = beat_peaks(os.path.join(root, f, key), float(f))[2:]
        mp = sum(bp) / len(bp) if bp else float("nan")
        if key == "base":
            mbase = mp
        mch = (mp / mbase - 1) * 100 if mbase else float("nan")
        spread = 50 * (max(bp) - min(bp)) / mp if bp else float("nan")
        bb = s["tip"].get("steady_change", float("nan"))
        crit = mch if model == "uvlm" else ch
        ok = "—" if key == "base" else ("yes" if abs(crit) < 2 else "**no**")
        lines.append(f"| {label} | {peak*100:.4f} | {ch:+.2f} % | {mp*100:.4f} ± {spread:.1f} % | {mch:+.2f} % | {h[0]*100:.4f} | {h[2]*100:.4f} | "
                     f"{bb:.2e} | {s.get('wall_time_per_beat_s', float('nan')):.1f} | {ok} |")
    lines.append("")
open(report, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
