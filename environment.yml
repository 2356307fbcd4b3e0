# A conda environment for the study, for users who work in conda: Python 3.11 and the exact
# versions of the reproduction (requirements.lock), installed by pip, so that both routes give
# the same packages. Create it from the top of a clone, then run Snakemake inside it:
#
#   conda env create -f environment.yml && conda activate edwards && snakemake --cores 2
#
# The rules carry no `conda:` directive (`--use-conda` is not needed and not supported): the
# workflow imports the package while it reads the rules, so every job runs in this environment.
name: edwards
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.lock
      - -e .
