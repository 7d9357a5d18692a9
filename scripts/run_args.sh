# Sourced by scripts/train_in_chunks.sh and scripts/train_detached.sh: what both read of a chunk's arguments.

# task_of [train.py options]: the task they name (--task), else train.py's default, tron1_flat.
task_of() {
  local task=tron1_flat i j
  for ((i = 1; i <= $#; i++)); do
    [[ "${!i}" == --task ]] && { j=$((i + 1)); task=${!j}; }
  done
  echo "$task"
}

# has_checkpoint LOG_ROOT TASK: whether a run of TASK under LOG_ROOT holds a model_<it>.pt.
has_checkpoint() { compgen -G "$1/$2/*/model_*.pt" > /dev/null; }
