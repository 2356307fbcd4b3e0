"""The paper's figures: plot functions (the loading a parameter of each), one specification
per figure. Its modules are listed in :mod:`edwards`."""
