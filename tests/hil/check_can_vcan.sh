#!/bin/sh
# check_can_vcan.sh (host, after the HIL boot): an independent decoder agrees.
# Frames the project encoded, captured with candump -L on vcan0 by
# test_can_vcan.sh, decode with cantools to the same physical values within one
# LSB, with valid CRC-8 and alive counters (tests/hil/can_agree.py).
BUILD=${BUILD:-build}
art=$BUILD/hil-artifacts/can_vcan
if [ ! -s "$art/candump.log" ]; then
    echo "not ok 1 - no candump capture in $art (did test_can_vcan.sh run?)"
    exit 0
fi
exec "$BUILD/venv/bin/python" tests/hil/can_agree.py "$art/candump.log" "$art/sent.jsonl" can_dbc/minibaja.dbc
