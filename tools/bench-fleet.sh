#!/bin/sh
# tools/bench-fleet.sh: a fleet on one DDS domain at scale (issue 18, item 5),
# on the host:
#   BUILD=dir [FLEET_SIZES="1 10 50 100"] tools/bench-fleet.sh
# For each N of FLEET_SIZES (default 1 10 50 100; at most 120, the console
# tracks 128): N stand-in vehicles v001.. (dbw-op-peer, one process each,
# DDS Security on, telemetry every 50 ms = 20 Hz, the daemon's rate) on a
# private domain over loopback (hil/dds/loopback.xml with
# MaxAutoParticipantIndex raised to N + 8, written to $BUILD/bench/fleet/),
# and the fleet console (identity fleetops: `console fleetops observe all`
# of make-pki.sh --fleet, one PKI of max(FLEET_SIZES) vehicles under
# $BUILD/bench/fleet/pki, made once):
#   1. cold: the console is started right after the N vehicles (all start
#      together): `dbw-console ... --expect N --count 1 --stats fleet`; its
#      discovery figure is the time from its start to the first telemetry of
#      the last vehicle (secure discovery: the console authenticates with
#      every vehicle, and in the mesh the vehicles with each other too).
#   2. settle: the vehicles' total CPU, sampled every 2 s, until three
#      successive samples differ by at most 2 points or 10 % (at most
#      FLEET_SETTLE_MAX s, default 300): the vehicles' own discovery is over.
#   3. join: a second console joins the settled fleet, `--expect N --count
#      FLEET_TABLES --interval 1 --stats` (default 10 tables: a 10 s window):
#      its discovery, the telemetry rate it receives per vehicle, the latency
#      (the sample's wall stamp to the console's take, same host), its CPU
#      (getrusage over the window) and its peak RSS (GNU time, when there);
#      beside it the vehicles' total CPU and RSS (/proc) over the console's run.
# The vehicles and consoles are stopped (SIGTERM, then SIGKILL) on every exit
# path. Prints one Markdown table (ratios against the N = 1 row of the same
# run), the largest N whose received rate per vehicle stays within 5 % of the
# nominal 20 Hz, and writes $BUILD/bench/rows/fleet.tsv (tools/bench_table.py's
# format). Raw output (each console's, each vehicle's log) in
# $BUILD/bench/fleet/. FLEET_TIMEOUT (default 300 s) bounds each console's
# wait for the N vehicles.
# FLEET_TOPOLOGY: mesh (hil/dds/loopback.xml, every participant
# sends discovery to every port of localhost, so each vehicle also discovers
# and authenticates every other: N (N - 1) / 2 handshakes on this host) or
# star (the default: each vehicle's only DDS peer is the console's port, a fixed
# participant index: the vehicles never meet, N handshakes; what N vehicles
# on N hosts cost the console). Measured on 2 cores, Cyclone DDS 0.10.2 (one
# run, with a HIL VM on the same cores part of the time): the mesh at 100
# vehicles did not converge (handshakes time out, some vehicles' Cyclone
# threads fsm/gc crash; Cyclone issues #1548, #1895).
set -eu
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
sizes=${FLEET_SIZES:-1 10 50 100}
tables=${FLEET_TABLES:-10}
timeout=${FLEET_TIMEOUT:-300}
topo=${FLEET_TOPOLOGY:-star}
case $topo in mesh | star) ;; *) echo "bench-fleet: FLEET_TOPOLOGY: mesh or star, not '$topo'" >&2; exit 2 ;; esac
settle_max=${FLEET_SETTLE_MAX:-300}
nominal_hz=20
out=$BUILD/bench/fleet
rows=$BUILD/bench/rows
peer_bin=$BUILD/bin/dbw-op-peer
con_bin=$BUILD/bin/dbw-console
for b in "$peer_bin" "$con_bin"; do
    [ -x "$b" ] || { echo "bench-fleet: $b missing (make)" >&2; exit 1; }
done
max=0
for n in $sizes; do
    case $n in '' | *[!0-9]*) echo "bench-fleet: FLEET_SIZES: '$n' is not a number" >&2; exit 2 ;; esac
    [ "$n" -ge 1 ] && [ "$n" -le 120 ] || { echo "bench-fleet: FLEET_SIZES: $n outside [1, 120]" >&2; exit 2; }
    [ "$n" -gt "$max" ] && max=$n
done
mkdir -p "$out" "$rows"
out=$(cd "$out" && pwd)
tck=$(getconf CLK_TCK)
timecmd=
if /usr/bin/time -f %M -o /dev/null true 2>/dev/null; then timecmd="/usr/bin/time -f %M -o"; fi

# --- the PKI: max vehicles and one observing console, made once -----------------
fleetfile=$out/fleet-$max.txt
want=$(i=1; while [ $i -le "$max" ]; do printf 'vehicle v%03d\n' $i; i=$((i + 1)); done
       echo "console fleetops observe all")
[ -f "$fleetfile" ] && [ "$(cat "$fleetfile")" = "$want" ] || echo "$want" >"$fleetfile"
pki=$out/pki-$max
t0=$(date +%s)
hil/security/make-pki.sh --fleet "$fleetfile" "$pki" >"$out/make-pki.log" 2>&1 ||
    { cat "$out/make-pki.log" >&2; exit 1; }
echo "bench-fleet: PKI of $max vehicles in $pki ($(($(date +%s) - t0)) s)" >&2

# --- processes: every one we start, stopped on any exit ---------------------------
pids=""
stop_all() {
    [ -n "$pids" ] || return 0
    # shellcheck disable=SC2086
    kill -TERM $pids 2>/dev/null || true
    j=0 alive=""
    while [ $j -lt 50 ]; do
        alive=""
        for p in $pids; do kill -0 "$p" 2>/dev/null && alive="$alive $p"; done
        [ -n "$alive" ] || break
        sleep 0.1
        j=$((j + 1))
    done
    # shellcheck disable=SC2086
    [ -z "$alive" ] || { echo "bench-fleet: SIGKILL to$alive (no exit 5 s after SIGTERM)" >&2; kill -KILL $alive 2>/dev/null || true; }
    for p in $pids; do wait "$p" 2>/dev/null || true; done
    pids=""
}
trap 'stop_all' EXIT
trap 'stop_all; exit 130' INT
trap 'stop_all; exit 143' TERM
trap 'stop_all; exit 129' HUP

# cpu_ticks PID...: utime + stime of the processes (clock ticks)
cpu_ticks() {
    for p in "$@"; do cat "/proc/$p/stat" 2>/dev/null; done |
        awk '{ sub(/^.*\) /, ""); s += $12 + $13 } END { printf "%d\n", s }'
}
# rss_kb PID...: their summed VmRSS (kB)
rss_kb() {
    for p in "$@"; do cat "/proc/$p/status" 2>/dev/null; done |
        awk '$1 == "VmRSS:" { s += $2 } END { printf "%d\n", s }'
}
now_ms() { date +%s%N | cut -c1-13; }
# field SED LINE
field() { printf '%s\n' "$2" | sed -n "$1"; }

res=$out/results.tsv
printf 'n\tcold_s\tsettle_s\tjoin_s\trate_hz\tp50_ms\tp99_ms\tmax_ms\tcon_cpu\tcon_rss_kb\tpeer_cpu\tpeer_rss_kb\tsamples\twin_s\n' >"$res"
dom=$((180 + $$ % 40))
run0=$(date +%s)
for n in $sizes; do
    d=$out/n$n
    rm -rf "$d"
    mkdir -p "$d"
    cfg=$d/cyclone.xml
    dom=$((dom + 1)) # each size on its own domain: nothing left from the last
    [ $dom -le 225 ] || dom=180
    sed "s|<MaxAutoParticipantIndex>[0-9]*</MaxAutoParticipantIndex>|<MaxAutoParticipantIndex>$((n + 8))</MaxAutoParticipantIndex>|" \
        hil/dds/loopback.xml >"$cfg"
    grep -q "<MaxAutoParticipantIndex>$((n + 8))<" "$cfg" ||
        { echo "bench-fleet: hil/dds/loopback.xml has no MaxAutoParticipantIndex to raise" >&2; exit 1; }
    ccfg=$cfg
    if [ "$topo" = star ]; then # the vehicles' only peer: the console's discovery port
        ci=$((n + 8))
        ccfg=$d/cyclone-console.xml
        sed "s|<ParticipantIndex>auto</ParticipantIndex>|<ParticipantIndex>$ci</ParticipantIndex>|" "$cfg" >"$ccfg"
        port=$((7400 + 250 * dom + 10 + 2 * ci))
        sed "s|<Peer Address=\"localhost\"/>|<Peer Address=\"127.0.0.1:$port\"/>|" "$cfg" >"$d/v.xml"
        mv "$d/v.xml" "$cfg"
        grep -q "127.0.0.1:$port" "$cfg" && grep -q "<ParticipantIndex>$ci<" "$ccfg" ||
            { echo "bench-fleet: hil/dds/loopback.xml: no Peer localhost / ParticipantIndex auto to change" >&2; exit 1; }
    fi
    export CYCLONEDDS_URI="file://$cfg"
    con="env CYCLONEDDS_URI=file://$ccfg $con_bin --sec-dir $pki --identity fleetops --domain $dom --timeout $timeout"
    echo "bench-fleet: N = $n on domain $dom: starting $n secure vehicles" >&2
    tn=$(date +%s)
    vpids=""
    i=1
    while [ $i -le "$n" ]; do
        v=$(printf 'v%03d' $i)
        "$peer_bin" --domain $dom --sec-dir "$pki" --identity $v --vehicle $v --period-ms 50 \
            >"$d/$v.log" 2>&1 &
        vpids="$vpids $!"
        pids="$pids $!"
        i=$((i + 1))
    done
    # 1. cold
    rc=0
    $con --expect "$n" --count 1 --interval 0.05 --stats fleet >"$d/cold.txt" 2>&1 &
    cp=$!
    pids="$pids $cp"
    wait $cp || rc=$?
    pids=${pids% $cp}
    [ $rc -eq 0 ] || { echo "bench-fleet: N = $n: cold console exit $rc:" >&2; tail -n 5 "$d/cold.txt" >&2; exit 1; }
    l1=$(grep '^fleet: vehicles' "$d/cold.txt" || true)
    cold=$(field 's/.* first telemetry \([0-9.]*\) s after.*/\1/p' "$l1")
    [ -n "$cold" ] || { echo "bench-fleet: N = $n: no discovery line in $d/cold.txt" >&2; exit 1; }
    echo "bench-fleet:   cold: all $n delivered $cold s after the console started" >&2
    # 2. settle
    # shellcheck disable=SC2086
    ts=$(now_ms) c_prev=$(cpu_ticks $vpids) prev=-1
    settle=-1 prev2=-1
    while :; do
        sleep 2
        # shellcheck disable=SC2086
        t=$(now_ms) c=$(cpu_ticks $vpids)
        pct=$(awk -v c="$c" -v p="$c_prev" -v t="$t" -v s="$ts" -v k="$tck" 'BEGIN { printf "%.1f", 100 * (c - p) / k / ((t - s) / 1000) }')
        echo "$pct" >>"$d/settle.txt"
        if [ "$prev2" != -1 ] && awk -v a="$pct" -v b="$prev" -v c="$prev2" 'function f(x, y) { d = x - y; if (d < 0) d = -d; return d <= 2 || d <= 0.1 * y }
                                      BEGIN { exit !(f(a, b) && f(b, c)) }'; then
            settle=$(($(date +%s) - tn))
            break
        fi
        prev2=$prev prev=$pct ts=$t c_prev=$c
        [ $(($(date +%s) - tn)) -lt "$settle_max" ] || { settle="> $settle_max"; break; }
    done
    echo "bench-fleet:   settled: the vehicles' CPU flat at $pct % (of one core, all $n) $settle s after they started" >&2
    # 3. join
    # shellcheck disable=SC2086
    c0=$(cpu_ticks $vpids) m0=$(now_ms)
    rc=0
    if [ -n "$timecmd" ]; then
        $timecmd "$d/join.rss" $con --expect "$n" --count "$tables" --interval 1 --stats fleet >"$d/join.txt" 2>&1 &
    else
        $con --expect "$n" --count "$tables" --interval 1 --stats fleet >"$d/join.txt" 2>&1 &
    fi
    cp=$!
    pids="$pids $cp"
    # shellcheck disable=SC2086
    prss=$(rss_kb $vpids)
    wait $cp || rc=$?
    pids=${pids% $cp}
    # shellcheck disable=SC2086
    c1=$(cpu_ticks $vpids) m1=$(now_ms)
    [ $rc -eq 0 ] || { echo "bench-fleet: N = $n: joining console exit $rc:" >&2; tail -n 5 "$d/join.txt" >&2; exit 1; }
    # shellcheck disable=SC2086
    prss2=$(rss_kb $vpids)
    [ "$prss2" -gt "$prss" ] && prss=$prss2
    l1=$(grep '^fleet: vehicles' "$d/join.txt" || true)
    l2=$(grep '^fleet: [0-9]* telemetry samples' "$d/join.txt" || true)
    l3=$(grep '^fleet: console CPU' "$d/join.txt" || true)
    join=$(field 's/.* first telemetry \([0-9.]*\) s after.*/\1/p' "$l1")
    got=$(field 's/^fleet: vehicles [0-9]*, telemetry from \([0-9]*\);.*/\1/p' "$l1")
    samples=$(field 's/^fleet: \([0-9]*\) telemetry samples in.*/\1/p' "$l2")
    win=$(field 's/.* samples in \([0-9.]*\) s .*/\1/p' "$l2")
    rate=$(field 's/.* s (\([0-9.]*\) Hz per vehicle).*/\1/p' "$l2")
    p50=$(field 's/.* p50 \([-0-9.]*\) ms p99.*/\1/p' "$l2")
    p99=$(field 's/.* p99 \([-0-9.]*\) ms max.*/\1/p' "$l2")
    lmax=$(field 's/.* max \([-0-9.]*\) ms$/\1/p' "$l2")
    ccpu=$(field 's/^fleet: console CPU \([0-9.]*\) % of one core.*/\1/p' "$l3")
    for x in join got samples win rate p50 p99 lmax ccpu; do
        eval "[ -n \"\$$x\" ]" || { echo "bench-fleet: N = $n: no '$x' in the --stats lines of $d/join.txt:" >&2; grep '^fleet:' "$d/join.txt" >&2; exit 1; }
    done
    [ "$got" -eq "$n" ] || { echo "bench-fleet: N = $n: telemetry from $got vehicles" >&2; exit 1; }
    crss=-
    [ -s "$d/join.rss" ] && crss=$(tail -n 1 "$d/join.rss")
    pcpu=$(awk -v c="$((c1 - c0))" -v k="$tck" -v ms="$((m1 - m0))" 'BEGIN { printf "%.1f", 100 * c / k / (ms / 1000) }')
    printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$n" "$cold" "$settle" "$join" "$rate" \
        "$p50" "$p99" "$lmax" "$ccpu" "$crss" "$pcpu" "$prss" "$samples" "$win" >>"$res"
    echo "bench-fleet:   join: $join s; $rate Hz per vehicle; p50 $p50 ms p99 $p99 ms; console CPU $ccpu %; vehicles' CPU $pcpu %" >&2
    stop_all
done
secs=$(($(date +%s) - run0))

# --- the table ----------------------------------------------------------------------
cmd="FLEET_TOPOLOGY=$topo FLEET_SIZES=\"$sizes\" BUILD=$BUILD tools/bench-fleet.sh"
awk -F '\t' -v topo="$topo" -v tables="$tables" -v nom="$nominal_hz" -v secs="$secs" -v cmd="$cmd" -v rowsf="$rows/fleet.tsv.tmp" -v hz="$(uname -n)" '
function r(a, b) { return (b + 0 == 0 || a == "-" || b == "-") ? "-" : sprintf(a / b < 10 ? "%.2fx" : "%.1fx", a / b) }
NR == 1 { next }
{
    k++; n[k] = $1; cold[k] = $2; set[k] = $3; join[k] = $4; rate[k] = $5; p50[k] = $6; p99[k] = $7; mx[k] = $8
    cc[k] = $9; cr[k] = $10; pc[k] = $11; pr[k] = $12
    if ($1 == 1) base = k
}
END {
    print "# fleet at scale: N secure dbw-op-peer vehicles (one process each, 20 Hz telemetry) and one"
    print "# dbw-console fleet (observe all) on one host, Cyclone DDS over loopback; ratios against the"
    print "# N = 1 row of this run (ours/N=1). cold: the console started with the vehicles; join: a"
    print "# console joining the settled fleet (rate, latency and CPU are its, over its " tables " s window)"
    print "# topology: " (topo == "star" ? "star (each vehicle'"'"'s only DDS peer is the console'"'"'s port: vehicles do not discover each other)" : "mesh (hil/dds/loopback.xml: every participant discovers and authenticates every other, the vehicles among themselves too)")
    print ""
    print "| N | discovery cold (s) | settled after (s) | discovery join (s) | rate per vehicle (Hz, nominal 20) | latency p50 (ms) | latency p99 (ms) | latency max (ms) | console CPU (% of a core) | console max RSS (kB) | vehicles CPU, all N (% of a core) | vehicles RSS, all N (kB) | cold / N=1 | join / N=1 | rate / N=1 | p50 / N=1 | p99 / N=1 | CPU / N=1 |"
    print "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    ok = "none"
    for (i = 1; i <= k; i++) {
        b = base ? base : 0
        printf "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", n[i], cold[i], set[i], join[i], rate[i], p50[i], p99[i], mx[i], cc[i], cr[i], pc[i], pr[i],
            b ? r(cold[i], cold[b]) : "-", b ? r(join[i], join[b]) : "-", b ? r(rate[i], rate[b]) : "-", b ? r(p50[i], p50[b]) : "-",
            b ? r(p99[i], p99[b]) : "-", b ? r(cc[i], cc[b]) : "-"
        if (rate[i] >= 0.95 * nom && (ok == "none" || n[i] + 0 > ok + 0)) ok = n[i]
    }
    print ""
    printf "largest N whose received telemetry rate per vehicle is within 5 %% of the nominal %d Hz (>= %.1f Hz): %s\n", nom, 0.95 * nom, ok
    printf "run time %d s\n", secs
    OFS = "\t"
    print "figure", "ours", "peer", "peer_value", "ratio", "goal", "verdict", "command" > rowsf
    for (i = 1; i <= k; i++) {
        pv = base ? "N = 1, same run" : "-"
        print "fleet of " n[i] " secure vehicles (" topo "): discovery, console started with them; ratio ours/peer", cold[i] " s", pv, base ? cold[base] " s" : "-", base ? r(cold[i], cold[base]) : "-", "-", "-", cmd > rowsf
        print "fleet of " n[i] " (" topo "): discovery, console joining the settled fleet; ratio ours/peer", join[i] " s", pv, base ? join[base] " s" : "-", base ? r(join[i], join[base]) : "-", "-", "-", cmd > rowsf
        print "fleet of " n[i] " (" topo "): telemetry received per vehicle (nominal 20 Hz); ratio ours/peer", rate[i] " Hz", pv, base ? rate[base] " Hz" : "-", base ? r(rate[i], rate[base]) : "-", "within 5 % of 20 Hz", (rate[i] >= 0.95 * nom ? "met" : "not met"), cmd > rowsf
        print "fleet of " n[i] " (" topo "): telemetry latency p50 / p99, stamp to console take; ratio ours/peer (p99)", p50[i] " / " p99[i] " ms", pv, base ? p50[base] " / " p99[base] " ms" : "-", base ? r(p99[i], p99[base]) : "-", "-", "-", cmd > rowsf
        print "fleet of " n[i] " (" topo "): console CPU, % of one core; ratio ours/peer", cc[i] " %", pv, base ? cc[base] " %" : "-", base ? r(cc[i], cc[base]) : "-", "-", "-", cmd > rowsf
    }
}' "$res" | tee "$out/table.md"
mv "$rows/fleet.tsv.tmp" "$rows/fleet.tsv"
