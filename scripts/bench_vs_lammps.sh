#!/usr/bin/env bash
# Speed of Remora's DEM engine against LAMMPS on the same dense resting JKR beds,
# in the same run (a benchmark, not a test: figures drift on a shared machine,
# compare the ratios).
#
# usage: scripts/bench_vs_lammps.sh [STEPS] [N ...]     (default: 2000 steps, N = 556 14000)
# needs: the `lmp` binary (Debian: apt-get install -y lammps) and mpirun for 2 cores.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
steps=${1:-2000}; shift || true
sizes=${*:-556 14000}
bin="$here/target/release/remora"
[ -x "$bin" ] || (cd "$here" && cargo build --release --quiet)
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps" >&2; exit 2; }
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cp -r "$here"/benches/data/. "$work/"
declare -A file=([556]=bed556.data [14000]=bed14000_L60.data)
lammps_ps() { # N procs -> particle-steps/s from LAMMPS' loop time
  local n=$1 np=$2 log
  if [ "$np" = 1 ]; then
    log=$(cd "$work" && lmp -in in.bench -var data "${file[$n]}" -var nsteps "$steps" -var dtfac 0.05 -log none)
  else
    log=$(cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$np" lmp -in in.bench -var data "${file[$n]}" -var nsteps "$steps" -var dtfac 0.05 -log none)
  fi
  echo "$log" | awk '/^Loop time of/ {printf "%.4e\n", $9*$12/$4}'
}
remora_ps() { # N threads
  "$bin" bench dem --particles "$1" --threads "$2" --steps "$steps" --dt-fraction 0.05 --json |
    python3 -c 'import json,sys; print("%.4e" % json.load(sys.stdin)["particle_steps_per_s"])'
}
printf "%-7s %-6s %-14s %-14s %s\n" N cores "LAMMPS ps/s" "Remora ps/s" "Remora/LAMMPS"
for n in $sizes; do
  for p in 1 2; do
    l=$(lammps_ps "$n" "$p"); r=$(remora_ps "$n" "$p")
    printf "%-7s %-6s %-14s %-14s %.2f\n" "$n" "$p" "$l" "$r" "$(python3 -c "print($r/$l)")"
  done
done
echo "(dt = 0.05 x Rayleigh time for both, $steps steps; Remora's own stable step is 0.1 x T_R, see README)"
