"""The DEM's fits and their uncertainties: estimators, bootstrap, histograms, distances. Its
modules are listed in :mod:`edwards`."""
