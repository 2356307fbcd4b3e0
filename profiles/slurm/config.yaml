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
# The small rules (seconds each, on the paper scene too) share submissions: every sbatch job
# pays 10-40 s of Snakemake starting twice (the job, then `srun` for the rule) and a status
# poll, more than these rules' own work. The plugin runs a group's jobs one after another
# (`--jobs 1` inside the group job), so the figures and the report go into two group jobs of
# three, side by side; the per-seed tables and their merge into one. pack, dem_fits and
# theory (minutes each on the paper scene) keep a job each.
groups:
  - grains=tables
  - merge=tables
  - fig1_force_distribution=figures
  - fig2_force_network=figures
  - fig3_shear_ratio=figures
  - fig4_shear_ratio_by_Z=figures
  - fig5_hydrostatic_load_by_Z=figures
  - report=figures
group-components:
  - figures=3
# One core per group job, as its jobs run one at a time (this also caps a rule's threads;
# every rule has 1).
cores: 1
# default-resources:
#   slurm_account: "your_account"
#   slurm_partition: "your_partition"
