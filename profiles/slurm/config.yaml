# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm).
#   mmc sweep configs/sweeps/paper.yaml -d /shared/results/paper-sweep --profile slurm
# mmc sweep runs Snakemake on the login node; each job is one `sbatch` of one mmc command.
# The sweep directory and the venv must be on a file system every node sees.
# Per-job threads and memory come from the rules (workflow: meso_macro/sweep/Snakefile):
#   nft 1 thread 600 MB, fit 1 / 400 MB, fem 1 / 1200 MB, localize 1 / 800 MB;
# runtime (minutes) nft 30, fit 15, fem 120, localize 30.  Change them here, not in the rules.
# A BEM campaign (nft.model: bem) runs each (level, realization) as a job of rule nft_part:
# 2 threads (FFT workers), memory from the grid (plan.json part_mem_mb), runtime 60; docs/bem.md.
executor: slurm
jobs: 100                   # sbatch jobs in the queue at once
cores: 256                  # cores requested from the cluster at once (also the cap on a job's threads)
latency-wait: 60            # s to wait for an artifact to appear on the shared file system
retries: 1                  # a preempted fem job reruns and continues its checkpoint (--resume)
printshellcmds: true
default-resources:
  slurm_partition: "normal" # edit: your partition
  slurm_account: "none"     # edit: your account (sacctmgr show associations user=$USER)
# Bigger FE meshes: more threads (CHOLMOD/BLAS and numba follow the job's threads) and memory.
set-threads:
  - fem=2
set-resources:
  fem:
    mem_mb: 2400
    runtime: 180
