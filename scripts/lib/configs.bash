# The benchmarks' configurations: MODE[:WORKERS][@BATCH][/ENVS][+OPTION=VALUE…], e.g.
# async:2@2000/8+async-update=split_kl or serial+warm-start=/tmp/demo.csv (a VALUE may be a
# path; its slashes become underscores in the run folder's name). Needs $batch (the default
# batch) set by the caller.

# Exits with a message naming the script ($1) for a configuration of another form.
check_configs() {
  local script=$1 config; shift
  [ $# -gt 0 ] || { echo "$script: --configs is empty" >&2; exit 2; }
  for config in "$@"; do
    [[ "$config" =~ ^(serial|sync:[1-9][0-9]*|async:[1-9][0-9]*)(@[1-9][0-9]*)?(/[1-9][0-9]*)?(\+[a-z][a-z-]*=[A-Za-z0-9._/-]+)*$ ]] ||
      { echo "$script: bad configuration '$config' (MODE[:WORKERS][@BATCH][/ENVS][+OPTION=VALUE…])" >&2; exit 2; }
  done
}

# config -> mode, workers, batch, envs, extra train options, the run folder's stem and the
# env steps of one update.
parse_config() {
  local c=$1 option
  extra_args=(); local extra_suffix=""
  if [[ "$c" == *+* ]]; then
    IFS=+ read -ra options <<< "${c#*+}"
    for option in "${options[@]}"; do extra_args+=("--${option%%=*}" "${option#*=}"); extra_suffix+="_${option/=/-}"; done
    extra_suffix=${extra_suffix//\//_}
    c=${c%%+*}
  fi
  envs=8; local envs_suffix=""
  if [[ "$c" == */* ]]; then envs=${c#*/}; envs_suffix="_e$envs"; c=${c%/*}; fi
  batch_of=$batch
  if [[ "$c" == *@* ]]; then batch_of=${c#*@}; c=${c%@*}; fi
  mode=${c%%:*}; workers=${c#*:}
  if [ "$mode" = serial ]; then workers=1; fi
  stem="${mode}${workers}_b${batch_of}${envs_suffix}${extra_suffix}"
  steps_per_update=$batch_of
  if [ "$mode" = async ]; then steps_per_update=$(((batch_of + workers - 1) / workers)); fi
}

