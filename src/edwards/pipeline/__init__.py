"""The workflow's side of the package: the validated scene, lineage checks, the jobs, their
logs and the recovery. Its modules are listed in :mod:`edwards`."""
