# How busy the machine was while a benchmark ran, so that a ratio measured on a shared,
# loaded machine is flagged instead of reported (a sync group in lockstep loses far more to
# a competing process than a serial run does). Source it; needs /proc/stat.

# Jiffies (1/100 s) the machine's CPUs spent busy: everything but idle and iowait (steal,
# time a hypervisor gave to others, counts as busy).
cpu_busy_jiffies() { awk '/^cpu / { print $2 + $3 + $4 + $7 + $8 + $9 }' /proc/stat; }

# run_timed FILE COMMAND…: runs COMMAND and writes "cores_ours cores_others" to FILE: the
# cores COMMAND and its children used on average (user + system over wall time), and the
# cores everything else on the machine used meanwhile.
run_timed() {
  local file=$1 before after times status=0
  shift
  before=$(cpu_busy_jiffies)
  times=$( { TIMEFORMAT='%R %U %S'; time "$@" > /dev/null 2>&3; } 3>&2 2>&1 ) || status=$?
  after=$(cpu_busy_jiffies)
  awk -v t="$times" -v b="$before" -v a="$after" 'BEGIN {
    split(t, x, " "); ours = (x[2] + x[3]) / x[1]; machine = (a - b) / 100 / x[1]
    others = machine - ours; if (others < 0) others = 0
    printf "%.2f %.2f\n", ours, others }' > "$file"
  return $status
}
