"""The paper's figures: plot functions, one specification per figure, the anisotropic figures.
Its modules are listed in :mod:`edwards`."""
