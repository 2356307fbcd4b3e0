"""Studies beyond the paper's figures: fabric and closure sensitivity, speed against accuracy.
Its modules are listed in :mod:`edwards`."""
