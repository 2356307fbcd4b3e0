# Conda environment for the study (the README's set-up needs only pip; this is for conda users
# and for `snakemake --use-conda`). Pins are those of pyproject.toml, installed by pip so that
# both routes give the same versions.
name: edwards
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e .
