#!/bin/bash
# One SLURM array task per case of a flem sweep.
#
# Written by `flem sweep SCENARIO --slurm` from the template scripts/slurm/sweep.sbatch of
# the flem sources; its fields (in double braces there) come from the options. Submit with `sbatch FILE`.
# Each task runs one case into its own folder (scenario.toml, .h5, summary.json, log.txt);
# `flem collect FOLDER` gathers them, `flem sweep SCENARIO --resubmit --slurm` reruns the
# cases that failed or never ran.
#SBATCH --job-name={{JOB_NAME}}
#SBATCH --array={{ARRAY}}
#SBATCH --time={{TIME}}
#SBATCH --mem={{MEM}}
#SBATCH --ntasks=1
#SBATCH --cpus-per-task={{CPUS}}
#SBATCH --output={{LOG_DIR}}/slurm-%A_%a.out
{{EXTRA}}
set -u

# The flem that wrote this script; set FLEM to use another.
FLEM=${FLEM:-{{FLEM}}}

# exec: the scheduler's SIGTERM at the time limit reaches flem, which writes a checkpoint
# and marks the case "interrupted" in its summary.json.
exec "$FLEM" run {{SCENARIO}} --case $SLURM_ARRAY_TASK_ID --threads $SLURM_CPUS_PER_TASK
