r"""Fabric and closure sensitivity of the transport equation (target ``sensitivity``).

Where does the theory's :math:`\beta = 5` come from? The paper solved eqs. (2)-(4) for
monodisperse round grains with Z = 4 and an isotropic fabric; this solver takes the fabric
:math:`P_{4\theta}` as input. The isotropic equation is solved on a grid of fabrics x closures
(:func:`grid`, config block ``sensitivity:``) with the scene's ``theory`` sample sizes.

Fabrics (quadruples of contact angles, radians, (F, 4); :func:`select_fabric`):
``dem`` -- the Z = 4 interior non-rattler grains of the packings (the rule ``theory``'s
subsample); ``dem_mono_<p>`` -- those whose four neighbours' diameters lie within ±p % of their
own (:func:`monodisperse_grains`; a small sample is flagged, and a fabric using all its grains
gets a bootstrap over them, :func:`bootstrap_fabric`); ``hardcore_<d>`` -- synthetic isotropic
hard-core fabrics, every gap between contacts >= d (:func:`edwards.transport.synthetic_fabric`,
the equilibrium "Tonks gas" of four hard arcs on the circle; d = 60 deg is the paper's
monodisperse idealisation, equal discs touching each other subtend 60 deg); ``rsa_<d>`` -- a
derivable alternative with the same hard core and other gap statistics, random sequential
addition of the contacts (Renyi's parking process on the circle, :func:`rsa_fabric`).
Literature: steric exclusion of contacts is the ingredient of the texture model of Troadec,
Radjai, Roux & Charmet, Phys. Rev. E 66, 041305 (2002), the paper's reference for
:math:`P_{4\theta}`; the Kirkwood superposition of pair angular correlations of contacting
neighbours of Jin, Puckett & Makse, Phys. Rev. E 89, 052207 (2014) would reduce to the
hard-core fabric for a bare 60 deg pair correlation. No tabulated :math:`P_{4\theta}` of
monodisperse random disc packings was found.

Closures (:func:`closures_of`): the modes of the registry :mod:`edwards.transport.modes` that
are predictions for the Z = 4 fabric, i.e. not the diagnostic ``flat`` (``full``, eqs. 2-3;
``separable`` and ``separable_geometric``, the two readings of eq. 4).

Per solve (:func:`summary_row`): σ in both readings (the Gaussian parameter of
:math:`P_s \propto \cos(\pi s/2) e^{-s^2/2\sigma^2}`, ``mle``/``lsq``, and the standard
deviation of s -- the paper calls its σ "the standard deviation"), β by every estimator,
:math:`P_f(0)` and the tail slope (:func:`pf_features_density`), L1 shape distances of
:math:`P_f, P_s, P_t` to the DEM's (:mod:`edwards.stats.distances`; theory densities moved onto the
DEM's bins by :func:`rebin_density`), iterations, convergence. A solve *reaches* the paper's
(σ, β) = (1/4, 5) if both lie within the report's theory tolerance (±10 %); *closest* is the
smallest largest relative deviation (:func:`recommendation`).
"""

from __future__ import annotations

from .fabrics import (
    BOOTSTRAP_STREAM,  # noqa: F401
    bootstrap_rng,  # noqa: F401
    check_loading,  # noqa: F401
    closures_of,  # noqa: F401
    grain_anisotropy,  # noqa: F401
    grid,  # noqa: F401
    min_separation_deg,  # noqa: F401
    monodisperse_grains,  # noqa: F401
    rsa_fabric,  # noqa: F401
    select_fabric,  # noqa: F401
    solve_files,  # noqa: F401
)
from .figure import DODGE_DEG, MARKERS, PANELS, figure_frame, plot_sensitivity  # noqa: F401
from .summary import (
    MD_COLUMNS,  # noqa: F401
    PAPER_BETA,  # noqa: F401
    PAPER_SIGMA,  # noqa: F401
    READINGS,  # noqa: F401
    TOLERANCE,  # noqa: F401
    bootstrap_fabric,  # noqa: F401
    dem_reference,  # noqa: F401
    deviation,  # noqa: F401
    markdown,  # noqa: F401
    ordering,  # noqa: F401
    pf_features_density,  # noqa: F401
    read_recommendation,  # noqa: F401
    rebin_density,  # noqa: F401
    recommendation,  # noqa: F401
    rms_s_from_sigma,  # noqa: F401
    state_sd,  # noqa: F401
    summary_row,  # noqa: F401
)


def source_files() -> list[str]:
    """The subpackage's source files (:func:`edwards.base.provenance.package_files`): the code
    inputs of the table and figure rules."""
    from ...base.provenance import package_files

    return package_files("studies/sensitivity")
