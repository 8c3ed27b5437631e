#!/bin/sh
# tools/sim-table.sh [DBW_SIM]: run every scenario of hil/scenarios (and the
# E-SSPC variants) with dbw-sim and print the metrics as a Markdown table
# (the README "dbw-sim" table). DBW_SIM defaults to $BUILD/bin/dbw-sim.
set -eu
BUILD=${BUILD:-build}
SIM=${1:-$BUILD/bin/dbw-sim}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
{
for f in hil/scenarios/*.ini; do
    "$SIM" "$f" | tail -n 1
    case $f in *-dc.ini) ;; *) "$SIM" "$f" --set control.controller=essp | tail -n 1 ;; esac
done
} | python3 -c '
import json, sys
cols = [("name", "scenario"), ("controller", "ctl"), ("cascade", "casc"), ("delay_comp", "dc"),
        ("speed_m_s", "v m/s"), ("lateral_rms_m", "lat RMS m"), ("lateral_max_m", "lat max m"),
        ("corner_lateral_rms_m", "corner RMS m"), ("heading_rms_rad", "head RMS rad"),
        ("steer_rms_rad", "steer RMS rad"), ("steer_rate_rms_rad_s", "rate RMS rad/s"),
        ("steer_sign_changes", "rate sign ch."), ("constraint_violations", "viol."),
        ("unconstrained_fraction", "uncon. frac"), ("kin_flops_per_step", "flops/step"),
        ("step_us_p50", "p50 us"), ("step_us_p99", "p99 us"), ("path_completed", "done"),
        ("sim_time_s", "t s")]
print("| " + " | ".join(c[1] for c in cols) + " |")
print("|" + "---|" * len(cols))
for line in sys.stdin:
    d = json.loads(line)
    def fmt(k):
        v = d[k]
        if isinstance(v, bool): return "yes" if v else "no"
        if isinstance(v, float): return ("%.0f" if k.startswith("kin_flops") else "%.4g") % v
        return str(v)
    print("| " + " | ".join(fmt(c[0]) for c in cols) + " |")
'
