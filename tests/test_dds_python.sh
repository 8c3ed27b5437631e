#!/bin/sh
# tests/test_dds_python.sh: an independent client of the operator interface
# (issue 14): Python with the `cyclonedds` package of the venv (built against
# the system's libddsc, with DDS Security), its types generated from the IDL
# by `idlc -l py`, against a secure vehicle: the dbw-op-peer stand-in (the real
# bridge and validation behind a fake vehicle) on loopback. tests/dds_client.py
# does the checks; this script numbers its TAP lines.
set -u
BUILD=${BUILD:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
PY=$BUILD/venv/bin/python
SEC=$BUILD/security
n=0
tap() { # reads "ok - x" / "not ok - x" / "# ..." lines and numbers them
    while IFS= read -r l; do
        case $l in
            "ok - "*) n=$((n + 1)); echo "ok $n - ${l#ok - }" ;;
            "not ok - "*) n=$((n + 1)); echo "not ok $n - ${l#not ok - }" ;;
            *) echo "$l" ;;
        esac
    done
}
fail() { n=$((n + 1)); echo "not ok $n - $*"; echo "1..$n"; exit 0; }
[ -x "$PY" ] || fail "the venv's python $PY exists (make venv)"
[ -x "$BUILD/bin/dbw-op-peer" ] || fail "$BUILD/bin/dbw-op-peer is built"
plugin=$("$PY" -c 'import cyclonedds, glob, os; print(glob.glob(os.path.join(os.path.dirname(cyclonedds.__file__), "_idlpy*.so"))[0])' 2>/dev/null) ||
    fail "the venv's cyclonedds has its idlc plugin (_idlpy)"
hil/security/make-pki.sh "$SEC" >/dev/null 2>&1 || fail "the test PKI in $SEC"
work=$(mktemp -d "${TMPDIR:-/tmp}/dbw-pydds.XXXXXX")
peer=""
cleanup() { [ -n "$peer" ] && kill "$peer" 2>/dev/null && wait "$peer" 2>/dev/null; cp "$work/peer.log" "$BUILD/test-logs/test_dds_python.peer.log" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
trap 'exit 143' TERM
mkdir -p "$BUILD/test-logs"
if (cd "$work" && idlc -l "$plugin" "$top/src/operator/dbw_msgs.idl") && [ -f "$work/dbw_msgs/msg/dds_/__init__.py" ]; then
    n=$((n + 1)); echo "ok $n - Python types generated from src/operator/dbw_msgs.idl by idlc -l py"
else
    fail "Python types generated from the IDL by idlc -l py"
fi
DOM=$((100 + ($$ + 37) % 100))
LB="file://$top/hil/dds/loopback.xml"
export CYCLONEDDS_URI="$LB"
"$BUILD/bin/dbw-op-peer" --domain "$DOM" --sec-dir "$SEC" >"$work/peer.log" 2>&1 &
peer=$!
echo "# vehicle stand-in: dbw-op-peer (FAKE vehicle, real bridge), secure, domain $DOM; client: $("$PY" -c 'import cyclonedds; import importlib.metadata as m; print("cyclonedds", m.version("cyclonedds"))' 2>/dev/null) on $(ldconfig -p | awk '/libddsc.so /{print $NF; exit}')"
for m in console observer nocred rogue; do
    PYTHONPATH=$work timeout 120 "$PY" tests/dds_client.py "$m" --domain "$DOM" --sec "$SEC" --loopback "$LB" >"$work/$m.out" 2>&1
    rc=$?
    tap <"$work/$m.out"
    [ $rc -eq 0 ] || { n=$((n + 1)); echo "not ok $n - dds_client.py $m exited $rc"; }
done
kill -0 "$peer" 2>/dev/null && { n=$((n + 1)); echo "ok $n - the vehicle stand-in ran through the whole test"; } ||
    { n=$((n + 1)); echo "not ok $n - the vehicle stand-in ran through the whole test"; sed 's/^/#   /' "$work/peer.log"; }
echo "1..$n"
