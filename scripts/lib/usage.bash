# Sourced by every script before it does anything: with --help or -h among the arguments,
# prints the script's header comment (what it does, its options) and exits 0.
for arg; do
  case "$arg" in
    --help | -h) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
  esac
done
