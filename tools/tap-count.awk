# tools/tap-count.awk: the strict reading of one TAP log for tools/run-tests.sh.
#
#   awk -v src=NAME -v need_plan=0|1 -v list=tests/expected-failures.txt -f tools/tap-count.awk LOG
#
# NAME is the log's source (a test binary or script name); a HIL boot's log
# (hil.log) holds several scripts, each after a line "# ---- SCRIPT", and its
# lines are attributed to that script. Prints one line per finding:
#   FAIL <text>     a failure (named in the runner's "failed:" list)
#   WHY <text>      after the first FAIL of each source: up to 3 of the "#"
#                   comment lines that follow it (the test's own account of
#                   the failure), so that the summary says why
#   XFAIL <text>    an expected failure found on the list
#   NOTE <text>     a listed expected failure measured with other numbers
#   RETRY <text>    a retry a test reported ("# RETRY ..." line)
#   SKIPLINE <text> a skip
# and last "COUNT pass fail skip xfail retry".
#
# Rules: "ok N" is a pass ("# SKIP" makes it a skip); "not ok N" is a
# failure unless it has "# SKIP" (a skip, cmocka's form) or "# TODO" and its
# (source, name) is on the list (an expected failure); a TODO that is not on
# the list is a failure; a listed entry of a source that ran whose test now
# passes, or no longer appears, is a failure (mend the list). The plans
# "1..N" of a source must add up to its number of results (a source with
# need_plan=1 must print one). "# runner: not ok: TEXT" lines are the
# runner's own findings (exit status, signal, timeout): failures.
function trim(s) { gsub(/^[ \t]+|[ \t]+$/, "", s); return s }
function add_src(s) { if (!(s in seen)) { seen[s] = 1; order[++nsrc] = s } }
BEGIN {
    cur = src; add_src(cur)
    nl = 0
    if (list != "") {
        while ((getline line < list) > 0) {
            if (line ~ /^[ \t]*(#|$)/) continue
            nf = split(line, f, /[ \t]\|[ \t]/)
            if (nf < 4) { printf "FAIL %s: malformed line (want SOURCE | TEST NAME | MEASURED | WHY): %s\n", list, line; bad_list++; continue }
            nl++; ls[nl] = trim(f[1]); ln[nl] = trim(f[2]); lm[nl] = trim(f[3]); lstate[nl] = "absent"
        }
        close(list)
    }
}
# a HIL boot's log: the section of each script
/^# ---- [^ ]+$/ { cur = substr($0, 8); add_src(cur); next }
/^# runner: not ok: / { fails++; printf "FAIL %s\n", substr($0, 19); next }
/^[ \t]*# RETRY / { retries++; t = $0; sub(/^[ \t]*# RETRY /, "", t); printf "RETRY %s: %s\n", cur, t; next }
/^[ \t]*#/ {
    if (want_why > 0) { t = trim($0); if (length(t) > 240) t = substr(t, 1, 237) "..."; printf "WHY %s\n", t; want_why-- }
    next
}
/^1\.\.[0-9]+/ { plan[cur] += substr($1, 4) + 0; hasplan[cur] = 1; next }
/^(not )?ok [0-9]+/ {
    results[cur]++
    want_why = 0
    isnot = ($1 == "not")
    text = $0; sub(/^(not )?ok [0-9]+( -)? ?/, "", text)
    if (toupper(text) ~ /# SKIP/) { skips++; printf "SKIPLINE %s: %s\n", cur, text; next }
    name = text
    if (isnot && toupper(text) ~ /# TODO/) {
        i = index(toupper(text), "# TODO"); name = trim(substr(text, 1, i - 1)); rest = substr(text, i + 6)
        hit = 0
        for (k = 1; k <= nl; k++) if (ls[k] == cur && ln[k] == name) { hit = k; break }
        if (hit) {
            xfails++; lstate[hit] = "todo"; printf "XFAIL %s: %s\n", cur, name
            if (lm[hit] != "" && index(rest, lm[hit]) == 0)
                printf "NOTE %s: \"%s\": the list says \"%s\", measured \"%s\"\n", cur, name, lm[hit], trim(rest)
        } else {
            fails++; printf "FAIL %s: %s  [# TODO not on the expected-failure list %s]\n", cur, text, list
        }
        next
    }
    for (k = 1; k <= nl; k++)
        if (ls[k] == cur && lstate[k] == "absent" && index(text, ln[k]) == 1) lstate[k] = isnot ? "failed" : "passed"
    if (isnot) { fails++; printf "FAIL %s: %s\n", cur, text; if (!(cur in whyd)) { whyd[cur] = 1; want_why = 3 } } else passes++
    next
}
END {
    fails += bad_list
    for (j = 1; j <= nsrc; j++) {
        s = order[j]
        if (need_plan && s == src && !hasplan[s] && results[s] > 0) { fails++; printf "FAIL %s: no TAP plan (1..N) printed\n", s }
        if (hasplan[s] && plan[s] != results[s] + 0) { fails++; printf "FAIL %s: TAP plan 1..%d but %d results\n", s, plan[s], results[s] + 0 }
    }
    for (k = 1; k <= nl; k++) {
        if (!(ls[k] in seen)) continue # that source did not run in this mode
        if (lstate[k] == "passed") { fails++; printf "FAIL %s: listed expected failure now passes: \"%s\" (mend %s)\n", ls[k], ln[k], list }
        else if (lstate[k] == "failed") { fails++; printf "FAIL %s: listed expected failure is no longer a # TODO line: \"%s\" (mend %s)\n", ls[k], ln[k], list }
        else if (lstate[k] == "absent") { fails++; printf "FAIL %s: listed expected failure no longer appears: \"%s\" (mend %s)\n", ls[k], ln[k], list }
    }
    printf "COUNT %d %d %d %d %d\n", passes, fails, skips, xfails, retries
}
