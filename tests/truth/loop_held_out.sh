#!/bin/bash
# The loop on the independent truth's held-out states: diagnose → effects file →
# plan with / without the effect terms → eval on held_out.csv → tool-centre error
# of the truth machine (truth-campaigns tool-centre). One line per case:
# kind case rms_without_um rms_with_um noise_sigma_um largest_slave_bound_um
# effects_written machine_file.
G=${G:-$PWD/target/release/gantrycomp}; T=${T:-$PWD/target/release/truth-campaigns}
root=${1:?usage: tests/truth/loop_held_out.sh OUT_DIR (from the repository root, after cargo build --release -p gantrycomp -p gantrycomp-truth)}; cases=${CASES:-8}
# A fresh folder only: nothing of the caller's is ever removed.
if [ -e "$root" ] && [ -n "$(ls -A "$root")" ]; then echo "$root is not empty" >&2; exit 2; fi
mkdir -p "$root"
for k in reversal servo_lag thermal_temp thermal_time pitch_fine racking sag abbe; do
  $T --out "$root/$k" --cases "$cases" --kind "$k" --geometry varied --seed 1 >/dev/null 2>&1
  for d in "$root/$k"/*/; do
    n=$(basename "$d"); w=$d/work; mkdir -p "$w"
    ( cd "$d"
      $G diagnose --machine machine.toml --calibration calibration.csv --measured measured.csv --effects-out work/e.toml >/dev/null 2>&1
      m=machine.toml
      # Both plans on a machine the axis card can hold: twice the cam spacing
      # when either plan exceeds the card's 2048 values.
      gen() { $G generate --machine $m --measured calibration.csv --drop-outliers "$@" >/dev/null 2>>work/g.err; }
      eff=(); grep -q '^\[\[effect\]\]' work/e.toml 2>/dev/null && eff=(--effects work/e.toml)
      if ! gen --out work/g0 || ! gen "${eff[@]}" --out work/g1; then
        if grep -q "axis card" work/g.err; then
          python3 -c "import re,sys;s=open('machine.toml').read();print(re.sub(r'cam_spacing_mm = ([0-9.]+)',lambda m:'cam_spacing_mm = %s'%(2*float(m.group(1))),s),end='')" > work/m.toml
          m=work/m.toml; rm -rf work/g0 work/g1; gen --out work/g0; gen "${eff[@]}" --out work/g1 || echo "$n: $(tail -1 work/g.err)" >&2
        fi
      fi
      $G eval --plan work/g0/plan.json --positions held_out.csv > work/ev0.csv 2>/dev/null
      $G eval --plan work/g1/plan.json --positions held_out.csv > work/ev1.csv 2>/dev/null
      a=$($T tool-centre --case . --eval work/ev0.csv --out work/tc0.csv 2>&1)
      b=$($T tool-centre --case . --eval work/ev1.csv --out work/tc1.csv 2>&1)
      r0=$(echo "$a" | sed -n 's/.*error RMS \([0-9.]*\) µm.*/\1/p'); r1=$(echo "$b" | sed -n 's/.*error RMS \([0-9.]*\) µm.*/\1/p')
      sig=$(echo "$b" | sed -n 's/.*noise σ \([0-9.]*\) µm.*/\1/p')
      bound=$(python3 -c "import json;p=json.load(open('work/g1/plan.json'));print(max(s['interp_bound_um'] for s in p['slaves']))")
      nef=$(grep -c '^\[\[effect\]\]' work/e.toml 2>/dev/null)
      echo "$k $n $r0 $r1 $sig $bound $nef $m" )
  done
done
