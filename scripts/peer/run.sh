#!/usr/bin/env bash
# Run the SPlisHSPlasH peer benchmark N times on calib's benchmark scene.
#
#   scripts/peer/run.sh [--runs N] [--nu NU] [--boundary 2|0] [other splishsplash_bench.py options]
#
# stdout: one JSON line per run, then one summary JSON line with the median loop_wall_s.
# stderr: setup and SPlisHSPlasH chatter. Every line is also appended to scripts/peer/out/results.jsonl.
# Any option not listed above (e.g. --threads 1, --stop-at 1.0, --max-dt 0.0025, --no-cache) is passed
# through to splishsplash_bench.py.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
RUNS=3
NU=0.2
BOUNDARY=2
PASS=()

usage() { sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; }
die() { echo "[peer/run] ERROR: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
    case "$1" in
        --runs) [ $# -ge 2 ] || die "--runs needs a value"; RUNS="$2"; shift 2 ;;
        --runs=*) RUNS="${1#*=}"; shift ;;
        --nu) [ $# -ge 2 ] || die "--nu needs a value"; NU="$2"; shift 2 ;;
        --nu=*) NU="${1#*=}"; shift ;;
        --boundary) [ $# -ge 2 ] || die "--boundary needs a value"; BOUNDARY="$2"; shift 2 ;;
        --boundary=*) BOUNDARY="${1#*=}"; shift ;;
        -h|--help) usage; exit 0 ;;
        *) PASS+=("$1"); shift ;;
    esac
done
[[ "$RUNS" =~ ^[1-9][0-9]*$ ]] || die "--runs must be a positive integer (got '$RUNS')"
[[ "$BOUNDARY" == 0 || "$BOUNDARY" == 2 ]] || die "--boundary must be 2 (volume maps) or 0 (Akinci particles)"

"$HERE/setup.sh" || die "setup.sh failed (see the messages above)"

mkdir -p "$HERE/out"
RESULTS="$HERE/out/results.jsonl"
LINES=()
for i in $(seq 1 "$RUNS"); do
    echo "[peer/run] run $i/$RUNS: nu=$NU boundary=$BOUNDARY ${PASS[*]:-}" >&2
    rc=0
    line="$("$HERE/.venv/bin/python" "$HERE/splishsplash_bench.py" \
            --nu "$NU" --boundary "$BOUNDARY" ${PASS[@]+"${PASS[@]}"})" || rc=$?
    line="$(printf '%s\n' "$line" | tail -n 1)"
    if [ -n "$line" ]; then
        echo "$line"
        echo "$line" >> "$RESULTS"
    fi
    [ "$rc" -ne 3 ] || die "run $i was aborted (--max-steps / --max-loop-wall reached); no median"
    [ "$rc" -eq 0 ] || die "run $i failed with exit code $rc (see stderr above)"
    [ -n "$line" ] || die "run $i printed no result line"
    LINES+=("$line")
done

summary="$(printf '%s\n' "${LINES[@]}" | "$HERE/.venv/bin/python" -c '
import json, statistics, sys
rs = [json.loads(l) for l in sys.stdin if l.strip()]
lw = [r["loop_wall_s"] for r in rs]
ws = [r["wall_s_per_sim_s"] for r in rs]
print(json.dumps({"summary": "median", "code": rs[0]["code"], "version": rs[0]["version"],
                  "boundary": rs[0]["boundary"], "viscosity_m2_s": rs[0]["viscosity_m2_s"],
                  "threads": rs[0]["threads"], "runs": len(rs),
                  "median_loop_wall_s": round(statistics.median(lw), 3),
                  "median_wall_s_per_sim_s": round(statistics.median(ws), 3),
                  "loop_wall_s_all": lw,
                  "noisy_runs": sum(1 for r in rs if r.get("quiet") is False)}))
')" || die "could not summarise the results"
echo "$summary"
echo "$summary" >> "$RESULTS"
case "$summary" in
    *'"noisy_runs": 0'*) ;;
    *) echo "[peer/run] WARNING: some runs shared the CPUs with other processes (\"quiet\": false); their times are inflated" >&2 ;;
esac
