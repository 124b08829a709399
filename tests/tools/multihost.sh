#!/usr/bin/env bash
# A fleet on three "hosts": network (and UTS) namespaces joined by a Linux bridge through
# veth pairs, like three machines on one switch. The master runs on host1, one worker on
# host2 and one on host3, all started through deploy/multihost/run-{master,worker}.sh with
# udpm ttl=1 and message authentication; qd-top watches from host3. Checks: the exact
# evaluation count, the same archive as qd-run, traffic over every veth, and qd-top showing
# both workers with their host names. Everything stays inside the test's own namespaces.
source "$(dirname "$0")/../integration/lib.sh"
source "$(dirname "$0")/tools_lib.sh"
enter_private_netns "$@"
command -v nsenter >/dev/null || skip "nsenter not found (util-linux)"
ip link add qdbr0 type bridge 2>/dev/null || skip "no Linux bridge support"
# No snooping: without an IGMP querier a snooping bridge may stop forwarding the group.
ip link set qdbr0 type bridge mcast_snooping 0
ip link set qdbr0 up

declare -A HOST
for h in 1 2 3; do
  unshare -nu -- sh -c "hostname host$h && exec sleep 600" &
  HOST[$h]=$!
  PIDS+=("${HOST[$h]}")
  # The namespaces exist before the shell inside has set its host name: wait for both.
  for _ in $(seq 1 100); do
    [ "$(readlink "/proc/${HOST[$h]}/ns/net" 2>/dev/null)" != "$(readlink /proc/self/ns/net)" ] &&
      [ "$(nsenter -t "${HOST[$h]}" -u hostname 2>/dev/null)" = "host$h" ] && break
    sleep 0.05
  done
  [ "$(nsenter -t "${HOST[$h]}" -u hostname)" = "host$h" ] || skip "cannot give host$h its own namespaces"
  ip link add "qdveth$h" type veth peer name eth0 netns "${HOST[$h]}" || skip "no veth support"
  ip link set "qdveth$h" master qdbr0 up
  nsenter -t "${HOST[$h]}" -n sh -c "ip link set lo up && ip addr add 10.77.0.$h/24 dev eth0 &&
    ip link set eth0 multicast on up && ip route add 224.0.0.0/4 dev eth0" || fail "host$h network set-up"
done
on_host() { local h=$1; shift; nsenter -t "${HOST[$h]}" -n -u -- "$@"; }

head -c 32 /dev/urandom >"$WORK/fleet.key"
cat >"$WORK/lan.pbtxt" <<'CFG'
name: "it_multihost"
seed: 31
task { name: "arm" arm { dof: 30 } }
archive { cvt { cells: 200 samples: 5000 } }
emitter { map_elites { batch_size: 100 } }
budget { max_evaluations: 12000 }
output { status_period_s: 0.25 }
CFG
run_master="$QD_SOURCE_DIR/deploy/multihost/run-master.sh"
run_worker="$QD_SOURCE_DIR/deploy/multihost/run-worker.sh"
export QD_MASTER QD_WORKER QD_TTL=1

on_host 3 timeout 90 "$QD_TOP" --lcm-url "udpm://239.255.76.67:7667?ttl=1" --key-file "$WORK/fleet.key" \
  --interval 0.25 --exit-on-done --plain >"$WORK/top.txt" 2>&1 &
top=$!
PIDS+=("$top")
# Heartbeats every 0.25 s: the run lasts about a second, and qd-top must see each worker.
for h in 2 3; do
  on_host "$h" timeout 90 bash "$run_worker" --threads 1 --id "w$h" --heartbeat 0.25 --key-file "$WORK/fleet.key" --exit-on-done \
    2>"$WORK/worker$h.err" &
  PIDS+=("$!")
done
expect_exit 0 on_host 1 timeout 90 bash "$run_master" "$WORK/lan.pbtxt" --out "$WORK/lan" --key-file "$WORK/fleet.key" \
  --quiet --no-plot
cp "$WORK/stdout" "$WORK/lan.json"
[ "$(json_field "$WORK/lan.json" evaluations)" = 12000 ] || fail "evaluations: $(cat "$WORK/lan.json")"
grep -q '"rejected":{}' "$WORK/lan.json" || fail "the master rejected messages: $(cat "$WORK/lan.json")"
grep -q "ttl=1" "$WORK/stderr" || fail "run-master.sh did not use ttl=1: $(cat "$WORK/stderr")"
wait_gone "$top" 5 || fail "qd-top did not see the run end"
for h in 2 3; do
  # Each worker says how much it did when it leaves (on the master's final status).
  for _ in $(seq 1 50); do grep -q " units, " "$WORK/worker$h.err" && break; sleep 0.1; done
  units=$(sed -n 's/.*: \([0-9]*\) units, .*/\1/p' "$WORK/worker$h.err")
  [ "${units:-0}" -gt 0 ] || fail "the worker on host$h served no unit: $(cat "$WORK/worker$h.err")"
  rx=$(awk -v i="qdveth$h:" '$1 == i { print $2 }' /proc/net/dev)  # this namespace's counters
  [ "$rx" -gt 0 ] || fail "no traffic from host$h"
done

grep -q "\[completed\]" "$WORK/top.txt" || fail "qd-top: $(tail -20 "$WORK/top.txt")"
grep -Eq '^  w2 +host2 ' "$WORK/top.txt" || fail "qd-top lacks w2 on host2: $(tail -12 "$WORK/top.txt")"
grep -Eq '^  w3 +host3 ' "$WORK/top.txt" || fail "qd-top lacks w3 on host3: $(tail -12 "$WORK/top.txt")"
grep -q " 0 undecoded" "$WORK/top.txt" || fail "qd-top had undecoded messages"

expect_exit 0 "$QD_RUN" "$WORK/lan.pbtxt" --workers 2 --out "$WORK/embedded" --quiet --no-plot
a=$(digest_of "$WORK/lan/checkpoint.pb")
b=$(digest_of "$WORK/embedded/checkpoint.pb")
[ "$a" = "$b" ] || fail "multi-host archive $a differs from embedded archive $b"
echo "multihost: ok (master on host1, workers on host2 and host3 over a bridge, ttl=1, HMAC; digest $a)"
