# tools/xcheck-compare.awk: compare two outputs of dbw-ctl-xcheck ("name value"
# lines, %.17g): the host's (first file) and a target's (second file).
#   awk -v rel=1e-9 -v abs=1e-12 -v what="..." -f tools/xcheck-compare.awk HOST TARGET
# Prints one TAP line: ok when both have the same names and every target
# value v agrees with the host's h: |v - h| <= abs or |v - h| <= rel * |h|.
# A comment line gives the count, the bit-identical count, the largest
# absolute and relative differences and where they are.
NR == FNR { ref[$1] = $2; order[++n] = $1; next }
{ got[$1] = $2; m++ }
END {
    bad = 0; same = 0; maxa = 0; maxr = 0; wa = "-"; wr = "-"; worst = ""
    for (i = 1; i <= n; i++) {
        k = order[i]
        if (!(k in got)) { bad++; if (worst == "") worst = k " missing"; continue }
        h = ref[k] + 0; v = got[k] + 0
        if (ref[k] == got[k]) { same++; continue }
        d = v - h; if (d < 0) d = -d
        ah = h < 0 ? -h : h
        r = ah > 0 ? d / ah : (d > 0 ? 1e300 : 0)
        if (d > maxa) { maxa = d; wa = k }
        if (ah > 0 && r > maxr) { maxr = r; wr = k }
        if (!(d <= abs || d <= rel * ah)) { bad++; if (worst == "") worst = k ": " got[k] " against " ref[k] }
    }
    if (m != n && worst == "") { bad++; worst = (m - n) " extra names" }
    printf "# %d values, %d bit-identical; max |diff| %.3g (%s), max relative diff %.3g (%s); tolerance rel %g or abs %g\n", \
        n, same, maxa, wa, maxr, wr, rel, abs
    if (n == 0) { print "not ok 1 - " what " (no host values)"; exit 0 }
    if (bad) print "not ok 1 - " what " (" bad " out of tolerance, first: " worst ")"
    else print "ok 1 - " what
}
