"""Edwards' single-grain density of states against DEM packings of frictionless discs.

A reproduction of P. T. Metzger and C. M. Donahue, "Elegance of disordered granular
packings: a validation of Edwards' hypothesis", Phys. Rev. Lett. 94, 148001 (2005).

The package has one folder per stage of the workflow, in the order of :data:`STAGES`; a
module imports only from its own stage and earlier ones (``tests/test_layering.py``).
:data:`MODULES` lists the stages and the one module at the top, :mod:`edwards.results`.

- :mod:`edwards.base`        what every stage stands on; imports nothing of the package.

  - :mod:`edwards.base.paper`        the paper's numbers (sigma = 1/4, beta = 5, 1/Z, 2Z - 4,
    Z = 3, 4, 5, ...).
  - :mod:`edwards.base.paths`        the layout of every file: one path template per kind.
  - :mod:`edwards.base.atomic`       the one atomic writer of every output.
  - :mod:`edwards.base.provenance`   versions, git commit, parameters and source files of outputs.
  - :mod:`edwards.base.numbers`      "a finite number or None": one rule, and the rule of a JSON
    leaf.
  - :mod:`edwards.base.isotropy`      the isotropic loading: one predicate of every stage.

- :mod:`edwards.formats`     the files between two stages: each format's writer, checked reader
  and version.

  - :mod:`edwards.formats.h5io`      the one HDF5 dataset writer and checked reader
    (checksums, seals).
  - :mod:`edwards.formats.packing`   the packing file (``packings/seed*.h5``; DEM -> tables).
  - :mod:`edwards.formats.tables`    the grain and contact tables (``tables/*.h5``; tables ->
    fits and theory), their columns and pandas readers.
  - :mod:`edwards.formats.fits_json` ``dem_fits.json`` and ``fit_parameters.json`` (fits ->
    figures, report, studies).

  The theory's files are written and read by the transport stage itself
  (:mod:`edwards.transport.io`, every mode's file): they serialise its one result type
  (:class:`edwards.transport.result.TheoryResult`).

- :mod:`edwards.dem`         DEM engine (subpackage): seeded blocked packings of discs.
- :mod:`edwards.tables`      from a packing to its tables.

  - :mod:`edwards.tables.loads`      per-grain Cartesian loads w_x, w_y, t, s (eq. 1)
    and contact rows.
  - :mod:`edwards.tables.order`      crystallisation diagnostics: hexatic order, Z = 6 fraction.

- :mod:`edwards.stats`       the DEM's fits and their uncertainties (also used by the theory).

  - :mod:`edwards.stats.fits`        every estimator of sigma and beta, for the DEM and
    the theory alike.
  - :mod:`edwards.stats.bootstrap`   per-packing sufficient statistics and bootstrap
    replicates of the fits.
  - :mod:`edwards.stats.ensemble`    histograms with resampling errors, DEM fits with intervals,
    P_f features (``dem_fits.json``).
  - :mod:`edwards.stats.distances`   L1 distances between the DEM's and the theory's densities.
  - :mod:`edwards.stats.l1`          the L1 distance of two densities on the same bins.
  - :mod:`edwards.stats.noise`       noise floors: the mean over every split into halves,
    corrected to the full sample, and the upper noise.
  - :mod:`edwards.stats.excess`      the distances of a fit claim with their bootstrap intervals.
  - :mod:`edwards.stats.populations` the DEM's populations as samples; mean of s and <w_x>/<w_y>
    with intervals.
  - :mod:`edwards.stats.headline`    the declared headline estimators and their measured robustness.
  - :mod:`edwards.stats.scaling`     the finite-pressure reference of <Z>: 4 + A p^a from the
                                     pressure study's fit and its bootstrap replicates.

- :mod:`edwards.transport`   the transport equation (eqs. 2-4; subpackage), per loading; its
  registry of theory modes (:mod:`edwards.transport.modes`) and its files.
- :mod:`edwards.fne`         the force network ensemble: Edwards' flat measure on the packings'
  own contact networks, no single-grain closure (subpackage; per-packing sampling, its
  files, the ensemble's per-Z numbers with the study's estimators).

  - :mod:`edwards.fne.network`     the equilibrium matrix of a packing's contact network, refusals.
  - :mod:`edwards.fne.basis`       its null space from one sparse LU of a square completion.
  - :mod:`edwards.fne.sampler`     coordinate hit-and-run in the rounded (Dikin) frame (numba).
  - :mod:`edwards.fne.diagnostics` integrated autocorrelation, split R-hat, ESS, MC errors.
  - :mod:`edwards.fne.loads`       the tables' loads (eq. 1) of any force state.
  - :mod:`edwards.fne.chains`      several chains of one packing, traces and snapshots.
  - :mod:`edwards.fne.io`          the per-packing file ``fne/seed*.h5``.
  - :mod:`edwards.fne.ensemble`    the scene's members fitted with the study's estimators per Z.
  - :mod:`edwards.fne.cost`        memory and CPU time of a packing, estimated before it starts.
- :mod:`edwards.pipeline`    the workflow's side: the validated scene, what each output was made
  from, the jobs. It knows every computing stage's parameters, so it stands above them.

  - :mod:`edwards.pipeline.config`   cross-field scene checks, names, scene reuse, precision floor.
  - :mod:`edwards.pipeline.scene`    a scene as one value: anisotropy, headline mode,
    figure loading, DEM spec.
  - :mod:`edwards.pipeline.lineage`  what each output was made from, checked by every stage.
  - :mod:`edwards.pipeline.jobs`     the workflow's jobs of a scene: rule names,
    benchmark paths, reuse.
  - :mod:`edwards.pipeline.priority` job priorities from expected cost
    (longest first; a cost model per rule).
  - :mod:`edwards.pipeline.joblog`   the log of one workflow job (overwritten; failures logged).
  - :mod:`edwards.pipeline.progress` progress lines of long jobs: elapsed time, the stopping rule.
  - :mod:`edwards.pipeline.recover`  the recovery after an interrupted run
    (refused while jobs live).
  - :mod:`edwards.pipeline.shown`    rule params as Snakemake's HTML report shows them.

- :mod:`edwards.figures`     the paper's figures.

  - :mod:`edwards.figures.plots`     data and plot functions, style, output; the loading
    (isotropic or not) is a parameter of each.
  - :mod:`edwards.figures.specs`     one specification per figure (inputs, data, plot, caption).
  - :mod:`edwards.figures.fne`       the figure of the force network ensemble (beta, sd(s) by Z).

- :mod:`edwards.report`      the fit-parameter report and the paper's claims judged.

  - :mod:`edwards.report.model`      the report as frozen dataclasses, and its one ``to_json``.
  - :mod:`edwards.report.build`      the report in one step: inputs -> model -> the three files.
  - :mod:`edwards.report.verdicts`   fit claims tested as fits; thresholds from the data
    (noise, scale).
  - :mod:`edwards.report.claims`     the paper's claims, each judged once: the rows and the summary.
  - :mod:`edwards.report.sections` ``fit_parameters.json``: the claims beside this run's values,
    for either loading (away from isotropy its section "Away from isotropy").
  - :mod:`edwards.report.byz`        its section "The theory by coordination number"
    (per-Z verdicts).
  - :mod:`edwards.report.fne`        its section "Which part of Edwards' construction fails" (FNE).
  - :mod:`edwards.report.markdown`   ``report.md``, one function per section.
  - :mod:`edwards.report.html`       ``report.md`` as an HTML page, shown inside
    ``snakemake --report``.

- :mod:`edwards.studies`     studies beyond the paper's figures.

  - :mod:`edwards.studies.sensitivity`     fabric and closure sensitivity of the transport
    equation (subpackage).
  - :mod:`edwards.studies.tradeoff`        the speed-accuracy study: generated scenes and metrics.
  - :mod:`edwards.studies.tradeoff_figure` its figure (error against time).
  - :mod:`edwards.studies.pressure`        the study across pressure: generated scenes, the
    jamming exponent, DEM against the FNE, the limit p -> 0.
  - :mod:`edwards.studies.pressure_figure` its figure (sd(s), beta per Z against <Z> - 4).

- :mod:`edwards.results`     one scene's results by name: :func:`open_results` (tables, fits,
  claims, figure data, theory densities with coordinates); it reads every stage's files.
"""

from .base.provenance import __version__  # noqa: F401  (one home: edwards.base.provenance)


def open_results(path):
    """The results of one scene, e.g. ``edwards.open_results("results/paper")``
    (:func:`edwards.results.open_results`)."""
    from .results import open_results as _open

    return _open(path)


#: The stages, earliest first: a module may import from its own stage and earlier ones only.
STAGES = (
    "base",
    "formats",
    "dem",
    "tables",
    "stats",
    "transport",
    "fne",
    "pipeline",
    "figures",
    "report",
    "studies",
)

MODULES = STAGES + ("results",)
