#!/bin/sh
# hil/security/make-pki.sh [--fleet FLEET] [OUTDIR]: a TEST PKI for DDS Security (issue 6).
#
# Makes, under OUTDIR (default build/security; never commit it, it holds keys):
#   ca.pem ca.key                   one test CA, used as identity CA and permissions CA
#   governance.xml governance.p7s   the domain's governance, S/MIME-signed by the CA
#   NAME/cert.pem NAME/key.pem      identity of NAME (vehicle, console, observer)
#   NAME/permissions.xml NAME/permissions.p7s   its permissions, signed by the CA
#   rogue/...                       an identity from ANOTHER CA (must be refused)
# With --fleet FLEET (issue 18), instead of vehicle/console/observer/rogue:
# one identity per line of FLEET (a text file; '#' starts a comment):
#   vehicle NAME                      a vehicle: publishes rt/NAME/dbw/<vehicle
#                                     topics>, reads rt/NAME/dbw/{command,path,tuning}
#   console NAME [command V...] [observe V...]
#                                     a console: commands (and reads everything of)
#                                     the vehicles after `command`, reads only the
#                                     telemetry, task_stats and events of those after
#                                     `observe`; `all` = every vehicle, present or
#                                     future (the DDS pattern rt/*/dbw/...)
# Names: a letter, then letters, digits and single underscores, at most 31
# (the vehicle names of the daemon's [dds] vehicle); each name once.
# Signing uses `openssl smime -sign -text`, the format Cyclone DDS expects.
# Re-running keeps an existing CA (delete OUTDIR to start over) and does
# nothing while OUTDIR/.complete is newer than this script and the governance.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
fleet=
if [ "${1-}" = --fleet ]; then
    [ $# -ge 2 ] || { echo "make-pki: --fleet needs a file" >&2; exit 2; }
    [ -r "$2" ] || { echo "make-pki: fleet file '$2': not readable" >&2; exit 2; }
    fleet=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")
    shift 2
fi
out=${1:-build/security}
days=3650
subj_base="/C=BR/O=dbw test"
# --- the fleet file, checked whole before anything is made ------------------------
fleet_vehicles= fleet_consoles=
valid_name() {
    case $1 in
        '' | [!A-Za-z]* | *[!A-Za-z0-9_]* | *__*) return 1 ;;
    esac
    [ ${#1} -le 31 ]
}
if [ -n "$fleet" ]; then
    lineno=0 seen=" "
    while IFS= read -r line || [ -n "$line" ]; do
        lineno=$((lineno + 1))
        line=${line%%#*}
        set -f; set -- $line; set +f
        [ $# -gt 0 ] || continue
        where="make-pki: $fleet:$lineno"
        kind=$1 name=${2-}
        case $kind in vehicle | console) ;; *)
            echo "$where: '$kind': expected 'vehicle NAME' or 'console NAME [command V...] [observe V...]'" >&2; exit 2 ;;
        esac
        valid_name "$name" || { echo "$where: $kind name '$name': a letter, then letters, digits, single underscores, at most 31" >&2; exit 2; }
        case $seen in *" $name "*) echo "$where: '$name' is named twice" >&2; exit 2 ;; esac
        seen="$seen$name "
        if [ "$kind" = vehicle ]; then
            [ $# -eq 2 ] || { echo "$where: 'vehicle $name' takes nothing after the name" >&2; exit 2; }
            fleet_vehicles="$fleet_vehicles $name"
        else
            shift 2
            mode=
            for w in "$@"; do
                case $w in command | observe) mode=$w ;; *)
                    [ -n "$mode" ] || { echo "$where: '$w': expected 'command' or 'observe' first" >&2; exit 2; }
                    [ "$w" = all ] || valid_name "$w" || { echo "$where: vehicle '$w': not a valid name" >&2; exit 2; } ;;
                esac
            done
            fleet_consoles="$fleet_consoles $lineno"
        fi
    done < "$fleet"
    [ -n "$fleet_vehicles" ] || { echo "make-pki: $fleet: no vehicle" >&2; exit 2; }
    # every vehicle a console names is in the file
    lineno=0
    while IFS= read -r line || [ -n "$line" ]; do
        lineno=$((lineno + 1))
        line=${line%%#*}
        set -f; set -- $line; set +f
        [ "${1-}" = console ] || continue
        shift 2
        for w in "$@"; do
            case $w in command | observe | all) continue ;; esac
            case " $fleet_vehicles " in *" $w "*) ;; *)
                echo "make-pki: $fleet:$lineno: vehicle '$w' is not in the fleet (vehicles:$fleet_vehicles)" >&2; exit 2 ;;
            esac
        done
    done < "$fleet"
fi

mkdir -p "$out"
out=$(cd "$out" && pwd)
umask 077
# up to date: nothing to do (make builds it on the host; the HIL test re-checks)
if [ -f "$out/.complete" ] && [ "$out/.complete" -nt "$here/make-pki.sh" ] &&
   [ "$out/.complete" -nt "$here/governance.xml" ] &&
   { [ -z "$fleet" ] || [ "$out/.complete" -nt "$fleet" ]; } &&
   [ "$(cat "$out/.complete")" = "${fleet:-default}" ]; then
    echo "make-pki: ${fleet:+fleet }PKI in $out is up to date"
    exit 0
fi
rm -f "$out/.complete"

q() { "$@" >/dev/null 2>&1 || { echo "make-pki: failed: $*" >&2; "$@"; exit 1; }; }

# --- CA ------------------------------------------------------------------------
if [ ! -f "$out/ca.pem" ] || [ ! -f "$out/ca.key" ]; then
    q openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 -days $days \
        -subj "$subj_base/CN=dbw test CA" -keyout "$out/ca.key" -out "$out/ca.pem"
fi

# identity NAME CA_PEM CA_KEY DIR
identity() {
    name=$1 capem=$2 cakey=$3 dir=$4
    mkdir -p "$dir"
    q openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 \
        -subj "$subj_base/CN=$name" -keyout "$dir/key.pem" -out "$dir/req.csr"
    q openssl x509 -req -in "$dir/req.csr" -CA "$capem" -CAkey "$cakey" -CAcreateserial -days $days -sha256 \
        -out "$dir/cert.pem"
    rm -f "$dir/req.csr"
}

sign() { # IN OUT (with the test CA)
    q openssl smime -sign -text -in "$1" -out "$2" -signer "$out/ca.pem" -inkey "$out/ca.key"
}

# --- governance ------------------------------------------------------------------
cp "$here/governance.xml" "$out/governance.xml"
sign "$out/governance.xml" "$out/governance.p7s"

# --- identities and permissions ----------------------------------------------------
# topics NAME...: rt/dbw/NAME, except names with a '/' or ROS 2's
# ros_discovery_info, which are taken as they are
topics() {
    for t in "$@"; do
        case $t in */* | ros_discovery_info) printf '          <topic>%s</topic>\n' "$t" ;;
                    *) printf '          <topic>rt/dbw/%s</topic>\n' "$t" ;; esac
    done
}
permissions() { # NAME "PUB TOPICS" "SUB TOPICS"
    name=$1
    set -f # the topics' wildcards are for DDS, not the shell
    {
        cat <<X
<?xml version="1.0" encoding="UTF-8"?>
<!-- permissions of '$name' (generated by hil/security/make-pki.sh) -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="${name}_grant">
      <subject_name>CN=$name,O=dbw test,C=BR</subject_name>
      <validity>
        <not_before>2020-01-01T00:00:00</not_before>
        <not_after>2045-01-01T00:00:00</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
X
        if [ -n "$2" ]; then
            printf '        <publish>\n          <topics>\n'; topics $2; printf '          </topics>\n        </publish>\n'
        fi
        if [ -n "$3" ]; then
            printf '        <subscribe>\n          <topics>\n'; topics $3; printf '          </topics>\n        </subscribe>\n'
        fi
        cat <<X
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
X
    } > "$out/$name/permissions.xml"
    set +f
    sign "$out/$name/permissions.xml" "$out/$name/permissions.p7s"
}

VEHICLE_PUB="telemetry task_stats event run_log command_ack path_active tuning_active"
OBSERVE_SUB="telemetry task_stats event"
CONSOLE_PUB="command path tuning"
# What every SROS2-enabled ROS 2 node needs (issue 14), so a ROS 2 node holding
# the console's or the observer's identity (e.g. `ros2 topic echo
# /dbw/telemetry` in an enclave made of these files) can run: the graph
# (ros_discovery_info), its log (rt/rosout), parameter events, and the
# services of its own parameters and type descriptions (requests rq/NODE/..,
# replies rr/NODE/..; any node name).
ROS_SRV="describe_parameters get_parameter_types get_parameters list_parameters set_parameters
         set_parameters_atomically get_type_description"
ROS_PUB="ros_discovery_info rt/rosout rt/parameter_events $(for s in $ROS_SRV; do printf 'rr/*/%sReply ' "$s"; done)"
ROS_SUB="ros_discovery_info rt/parameter_events $(for s in $ROS_SRV; do printf 'rq/*/%sRequest ' "$s"; done)"
# ns VEHICLE NAME...: the full topic names rt/VEHICLE/dbw/NAME
ns() { v=$1; shift; for t in "$@"; do printf 'rt/%s/dbw/%s ' "$v" "$t"; done; }

if [ -n "$fleet" ]; then
    for v in $fleet_vehicles; do
        identity "$v" "$out/ca.pem" "$out/ca.key" "$out/$v"
        permissions "$v" "$(ns "$v" $VEHICLE_PUB)" "$(ns "$v" $CONSOLE_PUB)"
    done
    made=$fleet_vehicles
    while IFS= read -r line || [ -n "$line" ]; do
        line=${line%%#*}
        set -f; set -- $line; set +f
        [ "${1-}" = console ] || continue
        name=$2; shift 2
        pub= sub= mode=
        for w in "$@"; do
            case $w in command | observe) mode=$w; continue ;; esac
            [ "$w" = all ] && w='*'
            if [ "$mode" = command ]; then
                pub="$pub $(ns "$w" $CONSOLE_PUB)"; sub="$sub $(ns "$w" $VEHICLE_PUB)"
            else
                sub="$sub $(ns "$w" $OBSERVE_SUB)"
            fi
        done
        identity "$name" "$out/ca.pem" "$out/ca.key" "$out/$name"
        permissions "$name" "$pub $ROS_PUB" "$sub $ROS_SUB"
        made="$made $name"
    done < "$fleet"
    echo "$fleet" > "$out/.complete"
    echo "make-pki: fleet PKI in $out (CA, governance,$made)"
    exit 0
fi

for n in vehicle console observer; do identity "$n" "$out/ca.pem" "$out/ca.key" "$out/$n"; done
permissions vehicle "$VEHICLE_PUB" "$CONSOLE_PUB"
permissions console "$CONSOLE_PUB $ROS_PUB" "$VEHICLE_PUB $ROS_SUB"
permissions observer "$ROS_PUB" "telemetry task_stats event $ROS_SUB"

# --- a rogue identity: valid-looking files from another CA --------------------------
mkdir -p "$out/rogue-ca"
q openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -sha256 -days $days \
    -subj "$subj_base/CN=rogue CA" -keyout "$out/rogue-ca/ca.key" -out "$out/rogue-ca/ca.pem"
identity console "$out/rogue-ca/ca.pem" "$out/rogue-ca/ca.key" "$out/rogue"
cp "$out/console/permissions.p7s" "$out/rogue/permissions.p7s"

echo default > "$out/.complete"
echo "make-pki: test PKI in $out (CA, governance, vehicle, console, observer, rogue)"
