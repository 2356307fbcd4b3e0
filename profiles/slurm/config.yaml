# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm, installed with the
# package). Every job is submitted with sbatch; its memory (mem_mb), wall time (runtime, in
# minutes) and cores (threads) come from the rules, sized on measured runs of the paper scene.
#
#   snakemake --profile profiles/slurm --default-resources slurm_account=ACCOUNT slurm_partition=PARTITION
#
# Account and partition are yours to set (on the command line as above, or uncomment below).
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
restart-times: 1
printshellcmds: true
# default-resources:
#   slurm_account: "your_account"
#   slurm_partition: "your_partition"
