"""What every stage stands on: the paper's numbers, the file layout, the atomic writer,
provenance, the isotropic loading. Imports nothing of the package. Its modules are listed in
:mod:`edwards`."""
