r"""The force network ensemble (FNE): Edwards' flat measure on a packing's own contact network,
with no single-grain closure (Snoeijer, Vlugt, van Hecke, van Saarloos, PRL 92, 054302 (2004)).

Every non-negative set of normal contact forces that balances every non-rattler and puts the
DEM's total force on each wall is equally likely: the uniform measure on the polytope
:math:`\{f \ge 0,\ A f = b\}` (:mod:`edwards.fne.network`). Its null space comes from one
sparse LU (:mod:`edwards.fne.basis`); the samples from coordinate hit-and-run in a rounded
frame (:mod:`edwards.fne.sampler`), several chains with their convergence checked
(:mod:`edwards.fne.diagnostics`, :mod:`edwards.fne.chains`); the per-grain loads of the
snapshots are the tables' (:mod:`edwards.fne.loads`); one HDF5 file per packing
(:mod:`edwards.fne.io`) and the ensemble's per-Z numbers with the study's estimators
(:mod:`edwards.fne.ensemble`).
"""
