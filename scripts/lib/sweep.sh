# Sourced by the sweep scripts (table-3-1.sh, fig-3-3.sh, ...): one job list, run whole, in
# shards (--shard, Slurm arrays, make -j, GNU parallel) and merged by `pam merge` into the
# bytes of the whole run. A script sets
#
#   sweep_name    the sweep's name        sweep_header  the first line of its rows (CSV)
#   sweep_runs    the merged rows' file   sweep_parts   where its shards' parts go
#
# (the merge also writes each job's seconds and host to sweep_timings, default
# RUNS-without-extension.timings.csv: times vary from run to run, the rows do not)
#
# and defines sweep_prepare (inputs every job needs, into $SWEEP_WORK; each shard makes its
# own, so no two tasks share a file), sweep_list (one job per line), sweep_job WORDS.. (one
# job: prints its rows) and sweep_summarise (the artefacts, from $sweep_runs), then calls
# `sweep_main "$@"`:
#
#   SCRIPT                 all of it on this machine: prepare, every job (JOBS at once),
#                          merge, summarise (the same bytes as any sharded run)
#   SCRIPT part I/N        shard I of N into $sweep_parts/part-I-of-N.part
#   SCRIPT part            the shard of this Slurm array task (SLURM_ARRAY_TASK_*)
#   SCRIPT merge           $sweep_parts/*.part -> $sweep_runs, then summarise
#   SCRIPT summarise       the artefacts again from $sweep_runs (no job runs)
#   SCRIPT list            the job list
#
# PAM=path runs that binary (default: built here, target/release/pam); JOBS=P runs P jobs
# at once within a shard (default 1); PARTS=dir puts the parts elsewhere; WORK=dir keeps
# the shard's work files there (a job may then reuse what an earlier run left, see the
# script) instead of a fresh temporary directory: one shard at a time, since shards side by
# side in one WORK would prepare the same files at once.

sweep_pam() {
  if [ -z "${PAM:-}" ]; then
    cargo build --release --quiet --manifest-path "$root/Cargo.toml"
    PAM="${CARGO_TARGET_DIR:-$root/target}/release/pam"
  fi
  export PAM
}

# Prepares the inputs in a fresh work directory and runs the shard "$1" ("" for Slurm's)
# into the part file "$2".
sweep_shard() {
  local shard=$1 part=$2 shard_arg=() header_arg=()
  [ -n "$shard" ] && shard_arg=(--shard "$shard")
  [ -n "$sweep_header" ] && header_arg=(--header "$sweep_header")
  if [ -n "${WORK:-}" ]; then
    SWEEP_WORK="$(realpath -m "$WORK")"
    mkdir -p "$SWEEP_WORK"
  else
    SWEEP_WORK="$(mktemp -d)"
    # shellcheck disable=SC2064 # the directory is fixed now
    trap "rm -rf '$SWEEP_WORK'" EXIT
  fi
  export SWEEP_WORK
  sweep_prepare
  sweep_list > "$SWEEP_WORK/jobs.txt"
  mkdir -p "$(dirname "$part")"
  "$PAM" -q sweep "$SWEEP_WORK/jobs.txt" --name "$sweep_name" "${header_arg[@]}" \
    "${shard_arg[@]}" --jobs "${JOBS:-1}" -o "$part" -- "$sweep_script" job
}

sweep_main() {
  sweep_script="$(realpath "$0")"
  sweep_parts="${PARTS:-$sweep_parts}"
  sweep_timings="${sweep_timings:-${sweep_runs%.*}.timings.csv}"
  local verb="${1:-all}"
  case "$verb" in
    job)
      shift
      sweep_job "$@"
      ;;
    list)
      sweep_list
      ;;
    all)
      sweep_pam
      local tmp
      tmp="$(mktemp -d)"
      sweep_shard 1/1 "$tmp/all.part"
      "$PAM" merge "$tmp/all.part" -o "$sweep_runs" --timings "$sweep_timings"
      rm -rf "$tmp"
      sweep_summarise
      ;;
    part)
      sweep_pam
      if [ -n "${2:-}" ]; then
        sweep_shard "$2" "$sweep_parts/part-${2%/*}-of-${2#*/}.part"
      elif [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
        sweep_shard "" "$sweep_parts/part-$SLURM_ARRAY_TASK_ID-of-${SLURM_ARRAY_TASK_COUNT:-?}.part"
      else
        echo "$0 part: give the shard (I/N) or run as a Slurm array task" >&2
        exit 2
      fi
      ;;
    merge)
      sweep_pam
      "$PAM" merge "$sweep_parts"/*.part -o "$sweep_runs" --timings "$sweep_timings"
      sweep_summarise
      ;;
    summarise)
      sweep_pam
      sweep_summarise
      ;;
    *)
      echo "$0: unknown verb \`$verb\` (all, part [I/N], merge, summarise, list)" >&2
      exit 2
      ;;
  esac
}
