# The workflow's own profile: Snakemake reads it on every run from the top of the clone
# (`--workflow-profile none` skips it; a `--profile` such as profiles/slurm adds to it).
#
# What makes a job rerun (README, "Rerunning after a change"): a missing output, an input newer
# than its outputs, a changed set of inputs, or changed params. Each rule's params hold exactly
# the settings its job reads and a digest of the contents of the code it runs, so a change to
# one setting or one file reruns exactly the jobs that read it. Snakemake's `code` trigger is
# off: for script rules it compares the script's modification time with the outputs', so a
# results tree copied or moved into another clone (where every file is new) would re-plan
# every job, packings included; the code digest in params catches every real edit instead.
rerun-triggers: [mtime, params, input, software-env]
