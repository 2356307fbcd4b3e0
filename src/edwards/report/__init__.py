"""The fit-parameter report: the paper's claims judged, fit_parameters.json, report.md and its
HTML page. Its modules are listed in :mod:`edwards`."""
