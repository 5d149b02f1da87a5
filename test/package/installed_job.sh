#!/bin/sh
# Runs a short job with the installed programs as user quadcrl, without systemd: package_test.cpp
# runs it with the source and build trees hidden (hidden_trees.hpp) from a copy outside them, as
#   sh installed_job.sh WORK_DIR
# quadcrld (/usr/bin, reading /etc/quadcrl/quadcrld.conf) on WORK_DIR/quadcrld.sock; a hover
# MLP job and a MuJoCo job (whose model must come from /usr/share/quadcrl), each watched to
# its end (120 s at most each); then a shutdown. Prints the client's output and, at the end,
# the daemon's log; stops the daemon on any failure.
set -eu
work=$1
socket=$work/quadcrld.sock
chown quadcrl:quadcrl "$work"
cd /
# Started directly, not in a subshell: $! must be the daemon itself (setpriv execs it) for the
# trap to stop it; its output goes to the log, never to the test's pipe, which it would hold open.
setpriv --reuid quadcrl --regid quadcrl --init-groups \
  /usr/bin/quadcrld --config /etc/quadcrl/quadcrld.conf --socket "$socket" --state-dir "$work/state" \
  >"$work/quadcrld.log" 2>&1 &
daemon=$!
trap 'kill $daemon 2>/dev/null || true; cat "$work/quadcrld.log"' EXIT
trap 'exit 1' INT TERM
i=0
until [ -S "$socket" ]; do
  i=$((i + 1)); [ $i -le 100 ] || { echo "installed_job: no socket $socket after 10 s"; exit 1; }
  sleep 0.1
done
q="timeout 120 setpriv --reuid quadcrl --regid quadcrl --init-groups /usr/bin/quadcrl"
$q submit --socket "$socket" --task hover --policy mlp --batch-steps 1000 --max-steps 2000 --watch
$q submit --socket "$socket" --task mujoco:inverted-pendulum --policy mlp --batch-steps 500 --max-steps 1000 --watch
$q list --socket "$socket"
$q shutdown --socket "$socket"
wait $daemon
