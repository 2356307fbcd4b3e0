"""Edwards' single-grain density of states against DEM packings of frictionless discs.

A reproduction of P. T. Metzger and C. M. Donahue, "Elegance of disordered granular
packings: a validation of Edwards' hypothesis", Phys. Rev. Lett. 94, 148001 (2005).

Modules and subpackages (one concept each; :data:`MODULES` lists them and a test keeps it complete):

- :mod:`edwards.paper`         the paper's numbers (sigma = 1/4, beta = 5, 1/Z, 2Z - 4, Z = 3, 4, 5, ...).
- :mod:`edwards.config`        cross-field scene checks, names, scene reuse, precision floor.
- :mod:`edwards.scene`         a scene as one value: anisotropy, headline mode, figure loading, DEM spec.
- :mod:`edwards.dem`           DEM engine (subpackage): seeded blocked packings of discs.
- :mod:`edwards.h5io`          the one HDF5 dataset writer and checked reader (checksums, seals).
- :mod:`edwards.recover`       the recovery after an interrupted run (refused while jobs live).
- :mod:`edwards.packing_io`    the packing HDF5 format (written atomically, read with checks).
- :mod:`edwards.order`         crystallisation diagnostics: hexatic order, Z = 6 fraction.
- :mod:`edwards.loads`         per-grain Cartesian loads w_x, w_y, t, s (eq. 1) and contact rows.
- :mod:`edwards.tables`        the grain and contact tables (HDF5) and their pandas readers.
- :mod:`edwards.fits`          every estimator of sigma and beta, for the DEM and the theory alike.
- :mod:`edwards.bootstrap`     per-packing sufficient statistics and bootstrap replicates of the fits.
- :mod:`edwards.stats`         histograms with resampling errors, DEM fits with intervals, P_f features.
- :mod:`edwards.transport`     the transport equation (eqs. 2-4; subpackage), per loading; its
                               registry of theory modes (:mod:`edwards.transport.modes`).
- :mod:`edwards.sensitivity`   fabric and closure sensitivity of the transport equation.
- :mod:`edwards.verdicts`      fit claims tested as fits; thresholds from the data (noise, scale).
- :mod:`edwards.claims`        the paper's claims, each judged once: the rows and the summary.
- :mod:`edwards.results_io`    checked readers of dem_fits.json and fit_parameters.json.
- :mod:`edwards.results`       one scene's results by name: :func:`open_results` (tables, fits,
                               claims, figure data, theory densities with coordinates).
- :mod:`edwards.figures`       the paper's figures: data and plot functions, style, output.
- :mod:`edwards.figures_aniso` the figures away from isotropy (P_x and P_y, theory by Z).
- :mod:`edwards.figure_specs`  one specification per figure (inputs, data, plot, caption).
- :mod:`edwards.report`        the fit-parameter report (claims beside this run's values).
- :mod:`edwards.report_byz`    its section "The theory by coordination number" (per-Z verdicts).
- :mod:`edwards.report_md`     its markdown text, one function per section.
- :mod:`edwards.report_aniso`  the report away from isotropy: DEM against theory, ratio check.
- :mod:`edwards.report_html`   report.md as an HTML page, shown inside ``snakemake --report``.
- :mod:`edwards.tradeoff`      the speed-accuracy study: generated scenes and metrics.
- :mod:`edwards.tradeoff_figure` its figure (error against time).
- :mod:`edwards.distances`     L1 distances between the DEM's and the theory's densities.
- :mod:`edwards.atomic`        the one atomic writer of every output.
- :mod:`edwards.provenance`    versions, git commit, parameters and source files of outputs.
- :mod:`edwards.lineage`       what each output was made from, checked by every stage.
- :mod:`edwards.paths`         the layout of every file: one path template per kind.
- :mod:`edwards.workflow_jobs` the workflow's jobs of a scene: rule names, benchmark paths, reuse.
- :mod:`edwards.joblog`        the log of one workflow job (overwritten; failures logged).
- :mod:`edwards.progress`      progress lines of long jobs: elapsed time, the stopping rule.
"""

from .provenance import __version__  # noqa: E402,F401  (one home: edwards.provenance)


def open_results(path):
    """The results of one scene, e.g. ``edwards.open_results("results/paper")``
    (:func:`edwards.results.open_results`)."""
    from .results import open_results as _open

    return _open(path)


MODULES = ("paper", "config", "scene", "h5io", "recover", "dem", "packing_io", "order", "loads",
           "tables", "fits", "bootstrap", "stats", "transport", "sensitivity", "verdicts",
           "claims", "results_io", "results", "figures", "figures_aniso", "figure_specs",
           "report", "report_md", "report_aniso", "report_byz", "report_html", "tradeoff", "tradeoff_figure",
           "distances", "atomic", "provenance", "lineage", "paths", "workflow_jobs", "joblog",
           "progress")
