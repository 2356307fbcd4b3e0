# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, installed with the
# package). Every job is submitted with sbatch; its memory (mem_mb), wall time (runtime, in
# minutes) and cores (threads) come from the rules, sized on measured runs of the paper scene.
#
#   snakemake --profile profiles/slurm --default-resources slurm_account=ACCOUNT slurm_partition=PARTITION
#
# Account and partition are yours to set (on the command line as above, or uncomment below).
# The cluster needs MinJobAge >= 120 s (`scontrol show config | grep MinJobAge`; SLURM's
# default is 300) for the status command below; see the README, "On a cluster".
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
restart-times: 1
printshellcmds: true
# Job states from squeue, not sacct: it works with and without job accounting (slurmdbd), and
# it reports a cancelled job as CANCELLED, where sacct's "CANCELLED by <uid>" is not matched
# by the plugin (2.8.0) and the run would wait on that job forever.
slurm-status-command: squeue
# First status check 10 s after a submission and after each finished job (plugin default 40 s,
# which made most of a short run's time waiting); squeue is then asked every 10-180 s.
slurm-init-seconds-before-status-checks: 10
# default-resources:
#   slurm_account: "your_account"
#   slurm_partition: "your_partition"
