#!/bin/bash
# The loop on the independent truth's held-out states: diagnose → effects file →
# plan with / without the effect terms → eval on held_out.csv → tool-centre error
# of the truth machine (truth-campaigns tool-centre). One line per case:
# kind case rms_without_um rms_with_um noise_sigma_um largest_slave_bound_um
# effects_written floor_um, floor_um the RMS the plan of the same case built
# without its effect (`--no-effect`: same machine, noise and states) leaves.
# SCALE=K multiplies every effect (truth-campaigns --effect-scale; 1: the
# suite's 3–10 × noise, 5: about the paper's servo lag). The lines also go to
# OUT_DIR/cases.txt; judge_loop.py then prints the acceptance per kind (lines
# starting with #) and the script exits 1 if a case fails it.
G=${G:-$PWD/target/release/gantrycomp}; T=${T:-$PWD/target/release/truth-campaigns}
root=${1:?usage: [SCALE=K] [CASES=N] [KINDS="racking sag"] tests/truth/loop_held_out.sh OUT_DIR (from the repository root, after cargo build --release -p gantrycomp -p gantrycomp-truth)}; cases=${CASES:-8}; scale=${SCALE:-1}
# A fresh folder only: nothing of the caller's is ever removed.
if [ -e "$root" ] && [ -n "$(ls -A "$root")" ]; then echo "$root is not empty" >&2; exit 2; fi
mkdir -p "$root"
here=$(cd "$(dirname "$0")" && pwd)
for k in ${KINDS:-reversal servo_lag thermal_temp thermal_time pitch_fine racking sag abbe}; do
  $T --out "$root/$k" --cases "$cases" --kind "$k" --geometry varied --seed 1 --effect-scale "$scale" >/dev/null 2>&1
  $T --out "$root/$k-floor" --cases "$cases" --kind "$k" --geometry varied --seed 1 --effect-scale "$scale" --no-effect >/dev/null 2>&1
  for d in "$root/$k"/*/; do
    n=$(basename "$d"); w=$d/work; mkdir -p "$w"
    ( cd "$d"
      $G diagnose --machine machine.toml --calibration calibration.csv --measured measured.csv --effects-out work/e.toml >/dev/null 2>&1
      m=machine.toml
      gen() { $G generate --machine $m --measured calibration.csv --drop-outliers "$@" >/dev/null 2>>work/g.err; }
      eff=(); grep -q '^\[\[effect\]\]' work/e.toml 2>/dev/null && eff=(--effects work/e.toml)
      gen --out work/g0 && gen "${eff[@]}" --out work/g1 || echo "$n: $(tail -1 work/g.err)" >&2
      f=$root/$k-floor/$n; mkdir -p "$f/work"
      $G generate --machine "$f/machine.toml" --measured "$f/calibration.csv" --drop-outliers --out "$f/work/g0" >/dev/null 2>>"$f/work/g.err"
      $G eval --plan "$f/work/g0/plan.json" --positions "$f/held_out.csv" > "$f/work/ev0.csv" 2>/dev/null
      fl=$($T tool-centre --case "$f" --eval "$f/work/ev0.csv" --out "$f/work/tc0.csv" 2>&1 | sed -n 's/.*error RMS \([0-9.]*\) µm.*/\1/p')
      $G eval --plan work/g0/plan.json --positions held_out.csv > work/ev0.csv 2>/dev/null
      $G eval --plan work/g1/plan.json --positions held_out.csv > work/ev1.csv 2>/dev/null
      a=$($T tool-centre --case . --eval work/ev0.csv --out work/tc0.csv 2>&1)
      b=$($T tool-centre --case . --eval work/ev1.csv --out work/tc1.csv 2>&1)
      r0=$(echo "$a" | sed -n 's/.*error RMS \([0-9.]*\) µm.*/\1/p'); r1=$(echo "$b" | sed -n 's/.*error RMS \([0-9.]*\) µm.*/\1/p')
      sig=$(echo "$b" | sed -n 's/.*noise σ \([0-9.]*\) µm.*/\1/p')
      bound=$(python3 -c "import json;p=json.load(open('work/g1/plan.json'));print(max(s['interp_bound_um'] for s in p['slaves']))")
      nef=$(grep -c '^\[\[effect\]\]' work/e.toml 2>/dev/null)
      echo "$k $n $r0 $r1 $sig $bound $nef $fl" )
  done
done | tee "$root/cases.txt"
# The acceptance per kind (tests/truth/judge_loop.py), exit 1 if a case fails.
python3 "$here/judge_loop.py" "$root/cases.txt"
