#!/bin/sh
# Runs a short job with the installed programs as user quadcrl, without systemd: package_test.cpp
# runs it with the source and build trees hidden (hidden_trees.hpp) from a copy outside them, as
#   sh installed_job.sh WORK_DIR
# quadcrld (/usr/bin, reading /etc/quadcrl/quadcrld.conf) on WORK_DIR/quadcrld.sock; a hover
# MLP job and a MuJoCo job (whose model must come from /usr/share/quadcrl), each watched to
# its end; then a shutdown. Prints the client's output and, at the end, the daemon's log.
set -eu
work=$1
as_quadcrl() { setpriv --reuid quadcrl --regid quadcrl --init-groups "$@"; }
socket=$work/quadcrld.sock
chown quadcrl:quadcrl "$work"
cd /
as_quadcrl /usr/bin/quadcrld --config /etc/quadcrl/quadcrld.conf --socket "$socket" --state-dir "$work/state" \
  2>"$work/quadcrld.log" &
daemon=$!
trap 'kill $daemon 2>/dev/null || true; cat "$work/quadcrld.log"' EXIT
i=0
until [ -S "$socket" ]; do
  i=$((i + 1)); [ $i -le 100 ] || { echo "installed_job: no socket $socket after 10 s"; exit 1; }
  sleep 0.1
done
q="as_quadcrl /usr/bin/quadcrl"
$q submit --socket "$socket" --task hover --policy mlp --batch-steps 1000 --max-steps 2000 --watch
$q submit --socket "$socket" --task mujoco:inverted-pendulum --policy mlp --batch-steps 500 --max-steps 1000 --watch
$q list --socket "$socket"
$q shutdown --socket "$socket"
wait $daemon
