# tests/hil/stall.sh: sourced by the HIL scripts, check_run.sh and hil/run
# (POSIX sh + POSIX awk: it runs in the VM's busybox as well as on the host).
#
# A HIL check may skip, and a HIL case may retry, only for a measured cause
# tied to THAT failure: a stall of the whole TCG VM, seen on the bus as a gap
# between two STEERING_REPORTs (dbw-plant sends one every 10 ms at SCHED_FIFO
# on its own CPU: a gap means the whole guest stopped) longer than the
# watchdog that tripped, inside the failure's time window.
#
# stall_tied BUSLOG [FROM_BYTE [TO_T]]: BUSLOG is a `candump -L` capture
# holding at least IDs 0x200, 0x210 and 0x700 of that attempt. The failure's
# time t_f is the first timeout-type fault on the bus:
#   - a PLC report turning ENABLED 1 -> 0 with DISENGAGE_REASON CMD_TIMEOUT
#     (watchdog 100 ms: DbwTimeoutMs of the GW_*_CMD frames) or
#     HEARTBEAT_TIMEOUT (300 ms: DbwTimeoutMs of GW_HEARTBEAT);
#   - the gateway's GW_FAULT turning active with CODE TIMEOUT, the watchdog
#     by SOURCE (hil/gateway-vcan.ini: DBC timeout + input_grace_s 0.25 s):
#     STEERING_PLC 300 ms, TRACTION_PLC 350, GPS 2000 (gps_timeout_s, the
#     dead-reckoning bound), COMPASS 550, WHEEL_SPEED 550, CRASH_SENSOR 350,
#     GATEWAY 1000 (enable_timeout_s).
# Only the first such fault counts (later ones follow from it), and only when
# it lies after byte FROM_BYTE of BUSLOG (default 0: the whole capture; the
# op tests pass the capture's size at the start of the check) and before bus
# time TO_T (epoch s, default: no bound). With STALL_POS_FILE set, the byte
# offset of that fault's line (or -1: none) is written there. The capture is
# read up to the first STEERING_REPORT after the fault (nothing later counts). The window is
# [t_f - watchdog - 0.5 s, t_f] (0.5 s: detection latency of the PLC, its
# report cycle and the gateway's supervisor on the TCG VM); the stall is tied
# when a STEERING_REPORT gap longer than the watchdog overlaps the window.
# Prints one line and returns 0 when tied:
#   STEERING_REPORT gap G ms (A-B s) > WHAT watchdog W ms, inside the failure window X-Y s (first timeout fault at T s: WHAT)
#
# A second measured cause: the daemon's CPU alone stopped (QEMU runs each
# vCPU as a host thread; the plant's CPU 0 went on, so no STEERING_REPORT gap
# shows it). dbw-timer-witness (tests/timer_witness_main.c), pinned to the
# daemon's CPU at SCHED_FIFO above every daemon thread, writes a "late CPU
# T_RELEASE T_WAKE LATE_MS" line for each wake-up that came too late; the file
# is $STALL_WITNESS (default $BUILD/hil-artifacts/witness.txt). For a PLC
# CMD_TIMEOUT or HEARTBEAT_TIMEOUT, the command silence is measured on the
# bus: from the last frame of the watched command before the fault (0x100
# steering; 0x101/0x102 traction; 0x011 heartbeat; on an authenticated bus
# (issue 16) their twins 0x110, 0x111/0x112 and 0x014, which stand for them;
# the capture must hold it) to the fault. The stall is tied when the witness's late intervals cover so
# much of that silence that the rest, the daemon's own share, is under half
# the watchdog: the daemon sends every 20 ms (the DBC's cycle) and its measured gaps without a
# witness line stayed under 41 ms; an own share of half the watchdog or more
# is not excused by a stall (it would be a finding of its own):
#   the daemon's CPU C stood still S ms of the F ms silence of 0xID before the WHAT (F - S = R ms < W/2 ms, half the W ms watchdog; dbw-timer-witness late A-B s; first timeout fault at T s)
# else returns 1 and prints why not ("no timeout-type fault on the bus", "the
# longest STEERING_REPORT gap in the window is G ms <= W ms", ...). Times are
# seconds from the capture's first frame.
stall_tied() {
    [ -s "$1" ] || { echo "no bus capture $1"; return 1; }
    awk -v from="${2:-0}" -v to="${3:-0}" -v posfile="${STALL_POS_FILE:-}" \
        -v witness="${STALL_WITNESS:-${BUILD:-build}/hil-artifacts/witness.txt}" '
    function hex(h,   i, v) { v = 0; h = toupper(h); for (i = 1; i <= length(h); i++) v = v * 16 + index("0123456789ABCDEF", substr(h, i, 1)) - 1; return v }
    function byte(d, k) { return hex(substr(d, 2 * k + 1, 2)) }
    function fault(t, w, what, cmd, tc) {
        if (tf != "" || first != "") return
        first = pos; tdone = t
        if (pos >= from + 0 && (to + 0 == 0 || t <= to + 0)) { tf = t; tw = w; twhat = what; tcids = cmd } else late = 1
    }
    BEGIN { split("300 350 2000 550 550 350", gw_w, " "); split("STEERING_PLC TRACTION_PLC GPS COMPASS WHEEL_SPEED CRASH_SENSOR", gw_n, " ") }
    {
        pos = bytes; bytes += length($0) + 1
        t = substr($1, 2, length($1) - 2) + 0
        if (t0 == "") t0 = t
        split($3, p, "#"); id = p[1]; d = p[2]
        # an authenticated command counts as its plain twin (the PLC watches either)
        cid0 = id
        if (id == "110") cid0 = "100"; else if (id == "111") cid0 = "101"; else if (id == "112") cid0 = "102"; else if (id == "014") cid0 = "011"
        if (cid0 == "100" || cid0 == "101" || cid0 == "102" || cid0 == "011") {
            seen[cid0] = id
            if ((cid0 in lastc) && t - lastc[cid0] > 0.03) { nc[cid0]++; cs[cid0, nc[cid0]] = lastc[cid0]; ce[cid0, nc[cid0]] = t }
            lastc[cid0] = t
        }
        if (id == "200") {
            if (first != "" && t > tdone) { ng++; gs[ng] = pt; ge[ng] = t; exit }
            ng++; gs[ng] = pt; ge[ng] = t; if (pt == "") gs[ng] = t; pt = t
            en = byte(d, 4) % 2; rs = byte(d, 5) % 16
            if (se == 1 && en == 0 && rs == 3) fault(t, 100, "steering PLC CMD_TIMEOUT", "100")
            if (se == 1 && en == 0 && rs == 4) fault(t, 300, "steering PLC HEARTBEAT_TIMEOUT", "011")
            se = en
        } else if (id == "210") {
            en = int(byte(d, 0) / 4) % 2; rs = int(byte(d, 3) / 16)
            if (te == 1 && en == 0 && rs == 3) fault(t, 100, "traction PLC CMD_TIMEOUT", "101 102")
            if (te == 1 && en == 0 && rs == 4) fault(t, 300, "traction PLC HEARTBEAT_TIMEOUT", "011")
            te = en
        } else if (id == "700") {
            src = byte(d, 0) % 16; code = byte(d, 1); act = byte(d, 2)
            if (act > 0 && code == 1 && !fa) {
                if (src == 0) fault(t, 1000, "GW_FAULT TIMEOUT of GATEWAY (enable)")
                else if (src <= 6) fault(t, gw_w[src], "GW_FAULT TIMEOUT of " gw_n[src])
            }
            fa = (act > 0 && code == 1)
        }
    }
    END {
        if (posfile != "") print (first == "" ? -1 : first) > posfile
        if (tf == "") {
            if (late) print "no timeout-type fault on the bus inside this check'"'"'s window (the first one came before it or after the bound)"
            else print "no timeout-type fault on the bus (the failure is not a watchdog trip)"
            exit 1
        }
        w0 = tf - tw / 1000 - 0.5; best = 0
        for (i = 1; i <= ng; i++) {
            g = ge[i] - gs[i]
            if (ge[i] >= w0 && gs[i] <= tf && g > best) { best = g; b0 = gs[i]; b1 = ge[i] }
        }
        if (best * 1000 > tw) {
            printf "STEERING_REPORT gap %d ms (%.3f-%.3f s) > %s watchdog %d ms, inside the failure window %.3f-%.3f s (first timeout fault at %.3f s: %s)\n", best * 1000, b0 - t0, b1 - t0, twhat, tw, w0 - t0, tf - t0, tf - t0, twhat
            exit 0
        }
        why = sprintf("the longest STEERING_REPORT gap in the failure window %.3f-%.3f s is %d ms <= the %s watchdog %d ms (first timeout fault at %.3f s)", w0 - t0, tf - t0, best * 1000, twhat, tw, tf - t0)
        # the command silence that tripped the watchdog: the longest gap of
        # the watched command(s) starting in the failure window (a gap still
        # open at the fault ends there)
        sil = 0; ncid = split(tcids, cid, " ")
        for (j = 1; j <= ncid; j++) {
            c = cid[j]
            if (!(c in lastc)) continue
            if (lastc[c] <= tf && tf - lastc[c] > sil) { sil = tf - lastc[c]; sa = lastc[c]; sb = tf; tcid = c }
            for (k = 1; k <= nc[c]; k++)
                if (cs[c, k] >= w0 && cs[c, k] <= tf && ce[c, k] - cs[c, k] > sil) { sil = ce[c, k] - cs[c, k]; sa = cs[c, k]; sb = ce[c, k]; tcid = c }
        }
        if (tcid == "") {
            for (j = 1; j <= ncid; j++) if (cid[j] in seen) { print why "; the watched command 0x" seen[cid[j]] " was not silent over 30 ms in that window (the PLC timed out with it on the bus), so the daemon CPU witness does not apply"; exit 1 }
            print why "; the watched command is not in the capture, so the daemon CPU witness does not apply"; exit 1
        }
        cov = 0; wl = ""; wn = 0; wcpu = ""
        while ((getline wline < witness) > 0) {
            wn++; split(wline, wf, " ")
            if (wf[1] != "late") continue
            a = wf[3] + 0; b = wf[4] + 0
            if (a < sa) a = sa
            if (b > sb) b = sb
            if (b > a) { cov += b - a; wcpu = wf[2]; wl = wl (wl == "" ? "" : ", ") sprintf("%.3f-%.3f", wf[3] - t0, wf[4] - t0) }
        }
        close(witness)
        if (wn == 0) { print why "; no daemon CPU witness (" witness " missing or empty)"; exit 1 }
        if (cov > 0 && (sil - cov) * 1000 < tw / 2) {
            printf "the daemon'"'"'s CPU %s stood still %.0f ms of the %.0f ms silence of 0x%s before the %s (%.0f - %.0f = %.0f ms < %d ms, half the %d ms watchdog; dbw-timer-witness late %s s; first timeout fault at %.3f s)\n", wcpu, cov * 1000, sil * 1000, seen[tcid], twhat, sil * 1000, cov * 1000, (sil - cov) * 1000, tw / 2, tw, wl, tf - t0
            exit 0
        }
        printf "%s; the daemon CPU witness covers %.0f ms of the %.0f ms silence of 0x%s (the rest %.0f ms >= %d ms, half the %d ms watchdog)\n", why, cov * 1000, sil * 1000, seen[tcid], (sil - cov) * 1000, tw / 2, tw
        exit 1
    }' "$1"
}
