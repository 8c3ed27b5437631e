# tests/hil/gw_common.sh: what the daemon's closed-loop HIL scripts share
# (tests/hil/test_gateway.sh, tests/hil/test_secoc.sh), sourced after
# tests/hil/stall.sh with BIN, IF, VEH, CFG, ART, ATT_MAX and PLANT_RT set:
#   tap OK TEXT / tap_s OK TEXT   TAP lines; tap_s is a skip with $SKIPNOTE
#                                 when set (the case's failure was tied to a
#                                 VM stall), tap is always strict;
#   failed_attempt CASE ATT BUSLOG [TO_T]  a failed attempt: when a stall is
#                                 tied to it, print the RETRY line (another
#                                 attempt follows), set $tied and return 0;
#                                 else say why not, clear $tied, return 1;
#   case_end CASE GOOD            set SKIPNOTE when the case failed and its
#                                 last attempt's failure was tied;
#   gw_run NAME SCENARIO SECONDS UNTIL_REGEX [gateway args...]  one closed-loop
#                                 run: candump ($GW_CANDUMP_FILTER, default
#                                 the commands and reports), dbw-plant on
#                                 SCENARIO (with $GW_PLANT_ARGS), the daemon;
#                                 stopped with SIGTERM once UNTIL_REGEX is in
#                                 its log (or after SECONDS); files in
#                                 $ART/NAME/ (candump.log truth.csv plant.err
#                                 gw.err gw.rc run.csv).
n=${n:-0}
SKIPNOTE=""
tap() { n=$((n + 1)); if [ "$1" -eq 0 ]; then echo "ok $n - $2"; else echo "not ok $n - $2"; fi; }
tap_s() {
    n=$((n + 1))
    if [ "$1" -eq 0 ]; then echo "ok $n - $2"
    elif [ -n "$SKIPNOTE" ]; then echo "ok $n - $2 # SKIP $SKIPNOTE"
    else echo "not ok $n - $2"; fi
}
failed_attempt() {
    if why=$(stall_tied "$3" 0 "${4:-0}"); then
        tied="attempt $2 of $ATT_MAX: $why"
        [ "$2" -lt "$ATT_MAX" ] && echo "# RETRY $1: attempt $2 failed, tied to a VM stall: $why"
        return 0
    fi
    tied=""
    echo "# $1: attempt $2 failed, no stall tied to it ($why): not retried"
    return 1
}
case_end() {
    SKIPNOTE=""
    [ "$2" -ne 0 ] && [ -n "$tied" ] && SKIPNOTE="the VM stalled, tied to the failure of the $tied"
    return 0
}
PIDS=""
GW_CANDUMP_FILTER=${GW_CANDUMP_FILTER:-"$IF,011:7FF,100:7FF,101:7FF,102:7FF,200:7FF,210:7FF,700:7FF"}
GW_PLANT_ARGS=${GW_PLANT_ARGS:-}
gw_run() {
    name=$1; scn=$2; secs=$3; until=$4; shift 4
    d=$ART/$name; rm -rf "$d"; mkdir -p "$d"
    candump -L "$GW_CANDUMP_FILTER" >"$d/candump.log" 2>/dev/null &
    cd_pid=$!
    # shellcheck disable=SC2086 # GW_PLANT_ARGS: words
    $PLANT_RT $BIN/dbw-plant --can $IF --vehicle $VEH --scenario "$scn" --truth "$d/truth.csv" \
        $GW_PLANT_ARGS >"$d/plant.out" 2>"$d/plant.err" &
    pl_pid=$!
    PIDS="$cd_pid $pl_pid"
    sleep 0.3
    $BIN/dbw-gatewayd --config $CFG --set run.run_log="$d/run.csv" "$@" 2>"$d/gw.err" &
    gw_pid=$!
    PIDS="$PIDS $gw_pid"
    t_end=$(($(date +%s) + secs))
    while [ "$(date +%s)" -lt $t_end ]; do
        sleep 0.3
        grep -Eq "$until" "$d/gw.err" && break
        kill -0 $gw_pid 2>/dev/null || break
    done
    sleep 0.5
    kill -TERM $gw_pid 2>/dev/null; wait $gw_pid; echo $? >"$d/gw.rc"
    kill -TERM $pl_pid 2>/dev/null; wait $pl_pid 2>/dev/null
    kill $cd_pid 2>/dev/null; wait $cd_pid 2>/dev/null
    PIDS=""
}
