r"""The transport equation of Metzger & Donahue (PRL 2005), eqs. (2)-(4), solved numerically.

One grain with Z = 4 frictionless contacts at angles :math:`\theta_1..\theta_4` carries normal
forces :math:`f_\gamma \ge 0`; its Cartesian loads are (eq. 1)

.. math::

    w_x = \tfrac12 \sum_\gamma f_\gamma |\cos\theta_\gamma|, \qquad
    w_y = \tfrac12 \sum_\gamma f_\gamma |\sin\theta_\gamma|,
    \qquad t = w_x + w_y, \quad s = (w_x - w_y)/t .

The maximum-entropy density of single-grain states (eq. 3) and the contact-force distribution
it implies (eq. 2) form a recursion, solved here as a fixed point:

.. math::

    \rho_g(w, \theta) = G(\theta)\, e^{-\lambda_x w_x - \lambda_y w_y}
        \prod_{\gamma=1}^4 P_{f\theta}(f_\gamma, \theta_\gamma)^{1/2}\, \Theta(f_\gamma),
    \qquad
    P_{f\theta}(f, \theta) = \Big\langle \tfrac14 \sum_\gamma \delta(\theta - \theta_\gamma)
        \delta(f - f_\gamma) \Big\rangle_{\rho_g} .

Method
------
* **Fabrics.** ``F`` angle quadruples drawn from :math:`P_{4\theta}` (the Z = 4 non-rattler
  grains of the packings, :func:`fabric_from_tables`, or a synthetic isotropic hard-core fabric,
  :func:`synthetic_fabric`). :math:`G` holds :math:`P_{4\theta}` fixed: every fabric carries
  weight ``1/F`` and the states of a fabric are normalised among themselves.
* **Stable cone (ray form).** For a fixed fabric the stable loads form a cone spanned by the (at
  most two) three-contact equilibria with non-negative forces (Lami,
  :math:`f_i \propto \sin(\theta_k-\theta_j)`), each normalised to ``t = 1``
  (:func:`stable_rays`). A state is ``a r_1 + b r_2`` with ``a, b >= 0``, ``t = a + b``,
  forces :math:`f = a f^{(1)} + b f^{(2)}` and ``s = u s_1 + (1-u) s_2`` with ``u = a/t``. The
  flat measure :math:`d^2w` is a per-fabric constant times ``da db = t dt du``; that constant is
  absorbed by :math:`G`. Singular fabrics (coincident or diametric contacts, the singular sets
  of the 4x4 solve) are handled exactly: their stable interval in ``s`` shrinks to a point.
  :func:`solve_forces_4x4` is the independent 4x4 oracle used by the tests.
* **Load samples.** For every fabric ``L`` stratified (Latin-hypercube) samples
  ``t ~ Gamma(2, scale)``, ``u ~ U(0, 1)``, drawn once and reused every iteration, so the
  iteration is a deterministic map whose convergence is measurable. The proposal's density is
  divided out in the log domain (importance weights).
* **Iteration.** Log weights :math:`\ln W = -\lambda\cdot w + \tfrac12\sum_\gamma \ln P(f_\gamma,
  \theta_\gamma) + \ln(t/q(t))`, per-fabric maximum subtracted before exponentiating,
  normalised per fabric; :math:`P_{f\theta}` is histogrammed from the weighted contacts with
  forces in units of the mean contact force (the free force scale), its far tail blended into an
  exponential fit where the histogram is thin (an empty bin would give an absorbing
  :math:`\ln P = -\infty`), and the next iteration uses its log, interpolated linearly in ``f``.
* **Start.** The flat-measure solution (no :math:`P^{1/2}` factor, :math:`\lambda_x = \lambda_y`),
  or an analytic ``exponential`` / ``gamma2`` start (used to test that the fixed point does not
  depend on the start).
* **Loading.** An isotropic ``ratio`` (1 up to rounding,
  :func:`edwards.base.isotropy.is_anisotropic`) solves at :math:`\lambda = 0`: the scaling identity
  :math:`\lambda_x\langle w_x\rangle + \lambda_y\langle w_y\rangle = 0` makes that the strict
  fixed point. Other ratios :math:`R = \langle w_x\rangle/\langle w_y\rangle` use
  :math:`\lambda = \mu(1, -R)` (opposite signs, the identity holds by construction) with
  :math:`\mu` found by root finding at every iteration; :math:`\lambda` is in units of the
  inverse mean contact force.
  The anisotropic iteration is relaxed and its histogram edge continuous
  (:mod:`edwards.transport.anisotropy`, which also holds the attainable range and the target
  ratio measured on the DEM tables, ``ratio: from_tables``).
  *Caveat, measured:* with multipliers of opposite sign the factor :math:`e^{|\lambda_x| w_x}`
  is bounded only by :math:`\prod P^{1/2}`; for states carried by a near-axial diametric pair
  this makes the force tail heavier at every iteration, so the anisotropic fixed point is held
  by the finite load samples: ``history['mean_force']`` departs from 1 (the scaling identity;
  a warning is logged beyond 2 %) and the answer depends on ``n_loads``/``t_scale_factor``.
  Ratios outside what the samples can reach raise ``ValueError`` before iterating.
* **Modes** (the registry :mod:`edwards.transport.modes`; :data:`MODES` and
  :data:`DIAGNOSTIC_MODES` are its names; the closure of the load factor,
  ``solver._load_factor``).
  ``full``: eqs. (2)-(3). Eq. (4), :math:`\rho_g \approx \rho_w(w)\rho_\theta(\theta)\Theta_S`,
  leaves open how :math:`\rho_w` is obtained from :math:`\prod P^{1/2}`; two readings, both
  on a ``(t, s)`` grid of cells, so that the load factor no longer sees the individual
  fabric except through :math:`\Theta_S`: ``separable`` -- the *arithmetic* reading,
  :math:`\rho_w` the marginal over fabrics of the full :math:`\rho_g` (the conditional mean of
  :math:`\prod P^{1/2}` at given ``(t, s)``, weighted by the previous iterate; unweighted, the
  plain iteration drifts); ``separable_geometric`` -- the mean-field (variational) reading,
  :math:`\ln\rho_w = E_\mathrm{flat}[\sum_\gamma \tfrac12\ln P(f_\gamma,\theta_\gamma) | t, s]
  + \mathrm{const}` under the flat-measure ensemble. ``flat`` (:data:`DIAGNOSTIC_MODES`): the
  flat measure alone (exact results: per fabric ``t ~ Gamma(2, lambda)``).
* **The mode registry** (:mod:`edwards.transport.modes`). Each mode is a
  :class:`~edwards.transport.modes.Mode`: ``name``, ``label`` (legends and report text),
  ``linestyle`` (figures), ``closure`` (what the solver computes), ``paper`` (the paper's
  theory: ``separable``), ``diagnostic`` (not a prediction: ``flat``) and ``populations``
  (``z4``: the Z = 4 grains only). Everything that decides about a mode reads it: the solver's
  accepted modes, the config check of ``theory.modes``
  (:func:`edwards.pipeline.config.check_scene`),
  the theory rule's wildcard, the sensitivity closures, the figures' styles and the report's
  names. **Headline rule** (one, :func:`~edwards.transport.modes.headline`): of the modes
  a scene solves, the paper's mode if listed, else the first; it names the default theory
  file of a scene, the report's ``paper_mode`` (the mode whose verdicts count) and the first
  theory curve of a figure. A new mode is one :func:`~edwards.transport.modes.register` call
  in ``modes.py`` (plus its closure in the solver, if new; a mode on an existing closure is
  solved as that closure, classified by :func:`~edwards.transport.modes.by_z` and named in
  files and jobs by :func:`edwards.base.paths.theory_stem`: tests/test_modes.py).
* **Modes by coordination number** (:func:`edwards.transport.modes.by_z`:
  ``full_by_z``, ``separable_by_z``, diagnostic ``dem_p_by_z``): the same equations on a
  mixture of populations Z = 3, 4, 5, 6 in the DEM's proportions, each on its own stable cone
  (:mod:`edwards.transport.cone`), one shared :math:`P_{f\theta}`, one multiplier fixed by the
  scaling identity :math:`\lambda\langle t\rangle = (\bar Z - 4)/2`
  (:mod:`edwards.transport.mixture`; files in the layout by Z of :mod:`edwards.transport.io`).
* **Results** (:mod:`edwards.transport.result`). The solvers return their working objects
  (:class:`TransportResult`, :class:`~edwards.transport.mixture.MixtureResult`, with the
  in-memory states a refinement needs); what consumers read is one type,
  :class:`~edwards.transport.result.TheoryResult`: the fields every mode shares and
  ``populations`` {Z: :class:`~edwards.transport.result.PopulationResult`} (the Z = 4 theory is one
  population). :func:`~edwards.transport.result.as_theory` converts at the boundary;
  :func:`write_theory` and :func:`read_theory` (:mod:`edwards.transport.io`) write and read
  every mode's file.
* **Degenerate settings.** At least :data:`MIN_FABRICS` fabrics with a stable state and
  :data:`MIN_LOADS` load samples per fabric (the workflow's schema holds the same minima), else
  ``ValueError`` naming the value.
* **Convergence.** Stop when the L1 change of the :math:`P_{f\theta}` bin masses is below
  ``tolerance_l1`` and :math:`\sigma` (``mle``) and :math:`\beta` (``mle`` and ``moments``)
  change by less than ``tolerance_params`` (relative) between iterations, after at least
  :data:`MIN_REDUCING_ITERATIONS` iterations that reduced the L1 change; a parameter that is
  not fitted blocks convergence. An anisotropic solve also stops when the L1 change is below
  ``loading.FLOOR_FRACTION`` of the sampling error of :math:`P_{f\theta}` (logged), and its
  changes are divided by the relaxation factor (the map's own residual).

Fits
----
Every estimate goes through :mod:`edwards.stats.fits`, the module of the DEM tables (same
estimators, bounds, binning and out-of-range policy), on the final states weighted by their
importance weights: :math:`\sigma` ``mle``, ``lsq`` (the Gaussian parameter of the paper's
:math:`P_s` form) and ``sd`` (the standard deviation of ``s``); :math:`\beta` ``mle``,
``moments``, ``lsq``, ``lsq_log``, ``tail``. A fit at a bound is NaN with the status "not
fitted (at bound)". ``lsq_log`` is the estimator compared with the paper's
:math:`\beta = 5` (:data:`BETA_PAPER_ESTIMATOR`; the paper judged its fits on semilogarithmic
plots).

File layout of ``results/<scene>/theory/<loading>_<mode>.h5`` (format version 4, Z = 4)
---------------------------------------------------------------------------------------
(A mode by Z has the layout of :mod:`edwards.transport.io`, ``kind = "mixture"``.)
Root attributes: ``format_version``, ``loading``, ``ratio_target``, ``ratio_achieved``,
(for a target measured on the DEM tables also :data:`SOURCE_ATTRS`: ``ratio_source`` =
"tables", ``ratio_dem``, ``ratio_dem_z4``, ``n_dem_grains``, ``n_dem_grains_z4``; absent,
the ratio is the config's number),
``mode``, ``fabric_source`` (text), ``n_fabrics`` (used), ``n_fabrics_dropped`` (no stable
state), ``n_loads``, ``seed``, ``converged`` (bool), ``iterations``, ``lambda_x``,
``lambda_y``, ``mean_ess`` (mean per-fabric effective sample size), ``beta_paper_estimator``,
plus provenance (``package_version``, ``versions``, ``git_commit``, ``parameters`` JSON).

``grids/``     bin edges: ``f_edges`` (n_f+1,) f/<f> on [0, f_max]; ``phi_edges`` (n_phi+1,)
               folded contact angle in [0, pi/2] (rad); ``fx_edges`` (n_x+1,) f_x/<f>;
               ``s_edges`` (n_s+1,) on [-1, 1]; ``t_edges`` (n_t+1,) t/<t> on [0, t_max].
``densities/`` ``P_ftheta`` (n_f, n_phi): joint density per unit f/<f> per radian of the full
               angle theta in [0, 2 pi) (folded bin mass / (4 dphi df)), so that its integral
               over f and theta is 1 minus the mass beyond f_max; ``P_f`` (n_f,), ``P_fx``
               (n_x,), ``P_s`` (n_s,), ``P_t`` (n_t,): densities per unit of their variable,
               normalised to total weight 1 (mass beyond the grid is omitted, not folded in).
``fits/``      attributes ``sigma_<est>`` for est in ``SIGMA_ESTIMATORS`` (mle, lsq, sd) and
               ``beta_<est>`` for est in ``BETA_ESTIMATORS`` (mle, moments, lsq, lsq_log,
               tail), NaN unless fitted, each with ``<name>_status`` ("fitted" or "not
               fitted (...)"); the same names as the estimators of ``dem_fits.json``.
``refinement/`` (optional) attributes of the refinement check of the numerical choices
               (:mod:`edwards.transport.refinement`, :func:`.refinement.flat_attrs`):
               ``tolerance``, ``passes``, ``max_relative_change``, ``base_<q>`` and per
               refinement ``r`` ``<r>_<q>``, ``<r>_rel_<q>``, ``<r>_description``,
               ``<r>_converged`` for the quantities q = sigma_mle, sigma_sd, beta_mle and
               beta of the paper's estimator; ``warm_start`` (bool): the refined solves
               started from the base's converged log density (:mod:`edwards.transport.warm`).
``history/``   1-D per-iteration datasets: ``l1``, ``sigma``, ``beta_mle``, ``beta_moments``,
               ``ratio``, ``lambda_x``, ``lambda_y``, ``mean_ess``, ``mean_force`` (the
               ensemble's mean contact force in the units of the P used to weight it; 1 at a
               true fixed point by the scaling identity) (iteration 0 = the start).

Folding: the loads depend on ``theta`` only through ``|cos theta|`` and ``|sin theta|``, so
:math:`P_{f\theta}` is estimated in the folded angle
:math:`\phi = \arctan(|\sin\theta|/|\cos\theta|)\in[0,\pi/2]`; this assumes the fabric is
statistically symmetric under reflections in the axes (true for an isotropic packing).
Forces are in units of the mean contact force <f>; ``f_x = f |cos theta|`` likewise.
"""

from .density import smooth_log_density
from .fabric import check_fabric, fabric_from_tables, read_fabric, stream_rng, synthetic_fabric
from .fitting import (
    BETA_BOUNDS,
    BETA_ESTIMATORS,
    BETA_PAPER_ESTIMATOR,
    SIGMA_BOUNDS,
    SIGMA_ESTIMATORS,
    beta_from_histogram,
    beta_mle_from_moment,
    fit_beta,
    fit_sigma,
    ps_density,
    sigma_from_histogram,
)
from .io import FORMAT_VERSION, SOURCE_ATTRS, TheoryFormatError, read_theory, write_theory
from .result import PopulationResult, TheoryResult, as_theory
from .anisotropy import (
    FROM_TABLES,
    RELAXATION,
    attainable_range,
    dem_load_ratio,
    read_dem_load_ratio,
)
from .kernels import load_samples
from . import modes
from .solver import (
    DIAGNOSTIC_MODES,
    GRID_DEFAULTS,
    INITIALS,
    MIN_FABRICS,
    MIN_LOADS,
    MIN_REDUCING_ITERATIONS,
    MODES,
    TransportResult,
    make_samples,
    solve,
)
from .stable_set import fold_angle, solve_forces_4x4, stable_rays

__all__ = [
    "BETA_BOUNDS",
    "BETA_ESTIMATORS",
    "BETA_PAPER_ESTIMATOR",
    "FORMAT_VERSION",
    "FROM_TABLES",
    "RELAXATION",
    "SOURCE_ATTRS",
    "attainable_range",
    "dem_load_ratio",
    "read_dem_load_ratio",
    "DIAGNOSTIC_MODES",
    "GRID_DEFAULTS",
    "INITIALS",
    "MIN_FABRICS",
    "MIN_LOADS",
    "MIN_REDUCING_ITERATIONS",
    "MODES",
    "SIGMA_BOUNDS",
    "SIGMA_ESTIMATORS",
    "PopulationResult",
    "TheoryFormatError",
    "TheoryResult",
    "TransportResult",
    "as_theory",
    "beta_from_histogram",
    "beta_mle_from_moment",
    "check_fabric",
    "fabric_from_tables",
    "fit_beta",
    "fit_sigma",
    "fold_angle",
    "load_samples",
    "make_samples",
    "modes",
    "ps_density",
    "read_fabric",
    "read_theory",
    "sigma_from_histogram",
    "smooth_log_density",
    "solve",
    "solve_forces_4x4",
    "stable_rays",
    "stream_rng",
    "synthetic_fabric",
    "write_theory",
]
