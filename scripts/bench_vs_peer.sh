#!/usr/bin/env bash
# Side-by-side speed of calib and SPlisHSPlasH on a benchmark scene (dam break, 10,000
# particles, 2 s: (1) 460 Pa s, the default; (2) 4,600 Pa s; (3) 1e-3 Pa s, water-like), in one
# run on this machine: RUNS runs of each, interleaved, medians and their ratio. Needs the
# machine otherwise idle. Usage: scripts/bench_vs_peer.sh [RUNS] [H_OVER_DX] [SCENE]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-3}
hdx=${2:-1.3}
scene=${3:-1}
# the peer's kinematic viscosity of each scene, mu / rho with rho = 2300 kg/m3
case "$scene" in
  1) nu=0.2 ;;
  2) nu=2.0 ;;
  3) nu=4.347826e-07 ;;
  *) echo "bench_vs_peer.sh: SCENE must be 1, 2 or 3 (got '$scene')" >&2; exit 2 ;;
esac
cargo build --release --quiet
scripts/peer/setup.sh >&2
calib_w=(); peer_w=()
for r in $(seq "$runs"); do
  c=$(./target/release/calib bench --scenes "$scene" --runs 1 --h-over-dx "$hdx" --json | grep '^{' | python3 -c 'import json,sys; print(json.load(sys.stdin)["wall_s_median"])')
  p=$(scripts/peer/.venv/bin/python scripts/peer/splishsplash_bench.py --nu "$nu" 2>/dev/null | tail -1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["loop_wall_s"])')
  echo "run $r: calib ${c} s, SPlisHSPlasH ${p} s" >&2
  calib_w+=("$c"); peer_w+=("$p")
done
python3 - "$hdx" "${calib_w[*]}" "${peer_w[*]}" "$scene" <<'PY'
import statistics, sys
h = sys.argv[1]; c = [float(x) for x in sys.argv[2].split()]; p = [float(x) for x in sys.argv[3].split()]
scene = sys.argv[4]
mc, mp = statistics.median(c), statistics.median(p)
print(f"scene ({scene}), 2.0 s simulated: calib (h/dx {h}) median {mc:.2f} s {c}; SPlisHSPlasH 2.19 median {mp:.2f} s {p}; calib/peer = {mc/mp:.2f}")
PY
