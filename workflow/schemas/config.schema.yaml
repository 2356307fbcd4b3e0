$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Configuration of the Metzger & Donahue (2005) reproduction. Validated before any job starts;
  defaults below are filled in by snakemake.utils.validate. Cross-field checks (min <= max,
  duplicate seeds, pressure limits, the scene's existence) live in edwards.pipeline.config.
type: object
required: [scene, scenes]
additionalProperties: false
properties:
  scene:
    type: string
    description: Name of the scene to build (a key of `scenes`).
    default: paper
  scenes:
    type: object
    minProperties: 1
    description: "Scene name -> its settings (the physics and the sample sizes of one study; outputs under results/<name>/)."
    additionalProperties:
      $ref: "#/$defs/scene"
  loadings:
    type: object
    default: {isotropic: {ratio: 1.0}}
    description: "Loading name -> its target ratio; a scene solves the theory for the loadings it lists (scene key `loadings`)."
    additionalProperties:
      type: object
      description: One mechanical loading of the transport equation.
      additionalProperties: false
      required: [ratio]
      properties:
        ratio:
          oneOf:
            - {type: number, exclusiveMinimum: 0}
            - {type: string, enum: [from_tables]}
          description: "Target <w_x>/<w_y> of the single-grain loads of the transport solution (1 is isotropic), or `from_tables`: the DEM's measured ratio of the mean w_x and w_y of the scene's interior non-rattler grains (all Z), read from its ensemble tables. Not the DEM's stress ratio sigma_xx/sigma_yy (scene key `stress_ratio`)."
  dem:
    type: object
    default: {}
    description: Settings of the DEM's integrator shared by every scene.
    additionalProperties: false
    properties:
      dt_max:
        type: number
        exclusiveMinimum: 0
        default: 0.5
        description: Largest FIRE time step (grain mass 1, spring constant 1); must stay below the stability limit 2/sqrt(12) = 0.577.
      max_steps:
        type: integer
        minimum: 1
        default: 3000000
        description: Step budget of one packing; a packing that is not blocked by then fails.
  tradeoff:
    type: object
    default: {}
    description: Settings of the speed-accuracy study (target `tradeoff`; see edwards.studies.tradeoff).
    additionalProperties: false
    properties:
      base: {type: string, default: paper, description: Scene the knobs are varied from.}
      n_bootstrap: {type: integer, minimum: 10, description: "Bootstrap replicates of the generated scenes' dem_fits (the base keeps its own)."}
      loading: {type: string, default: isotropic, description: The loading whose theory is compared.}
      knobs:
        type: object
        default: {}
        description: "Knob name -> {settings: [overrides of the base scene], common: overrides applied to every setting, reference: index of the setting compared against (default: the last)}."
        additionalProperties:
          type: object
          description: "One knob: the settings of the base scene it varies."
          additionalProperties: false
          required: [settings]
          properties:
            settings:
              type: array
              minItems: 2
              items: {type: object}
              description: "Overrides of the base scene, one generated scene each (at least 2)."
            common: {type: object, default: {}, description: Overrides applied to every setting of the knob.}
            reference: {type: integer, description: "Index of the setting the others are compared against (default: the last)."}
  pressure:
    type: object
    default: {}
    description: "Settings of the study across pressure (target `pressure`, outputs under results/pressure/; see edwards.studies.pressure): one generated scene per pressure, named pressure_p<p>."
    additionalProperties: false
    properties:
      base: {type: string, default: paper, description: Scene the pressure scenes are derived from.}
      loading: {type: string, default: isotropic, description: "The loading of the generated scenes (the theory by coordination number solves isotropic loadings only)."}
      common:
        type: object
        default: {n_grains: 4000, seeds: [1, 2, 3, 4], theory: {modes: [full_by_z, dem_p_by_z, fne]}, fit: {n_bootstrap: 200}}
        description: "Overrides of the base scene applied at every pressure (scene keys; `n_seeds: k` for the first k seeds; `theory` and `fit` merged key by key)."
      pressures:
        type: array
        default: [1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2]
        description: "The pressures (at least 2; empty: no study, no generated scenes), each a number or a mapping {pressure: p, <overrides of that scene>} (e.g. a looser force_tolerance at 1e-5)."
        items:
          anyOf:
            - {type: number, exclusiveMinimum: 0}
            - type: object
              required: [pressure]
              properties:
                pressure: {type: number, exclusiveMinimum: 0}
      variants:
        type: array
        default: []
        description: "Other packing protocols, each compared with the study's own at one of its pressures: a mapping {name: <letters, digits, _>, pressure: p, <overrides of that scene>} (e.g. `ladder: []`, a direct compression from the random deposition); scene pressure_p<p>_<name>, its own packings; left out of the power law and the p -> 0 limits."
        items:
          type: object
          required: [name, pressure]
          properties:
            name: {type: string, pattern: "^[A-Za-z0-9_]+$"}
            pressure: {type: number, exclusiveMinimum: 0}
      n_bootstrap: {type: integer, minimum: 10, default: 2000, description: "Bootstrap replicates (over packings, within each pressure) of the fit <Z> - 4 = A p^a."}
      seed: {type: integer, minimum: 0, default: 0, description: Seed of that bootstrap.}
  sensitivity:
    type: object
    default: {}
    description: "Fabric and closure sensitivity of the theory (target `sensitivity`, outputs under results/<scene>/sensitivity/; see edwards.studies.sensitivity). Sample sizes and solver settings are the scene's `theory` block."
    additionalProperties: false
    properties:
      loading: {type: string, default: isotropic, description: "Loading solved (a key of the top-level `loadings`)."}
      closures:
        type: [array, "null"]
        items: {type: string}
        default: [full, separable, separable_geometric]
        description: "Closures (modes of the registry edwards.transport.modes that are predictions of the Z = 4 fabric; the diagnostic `flat` is refused); null = every such mode."
      dem: {type: boolean, default: true, description: "Solve with the scene's DEM Z = 4 fabric (fabric `dem`)."}
      monodisperse_tolerances:
        type: array
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
        default: [0.05, 0.10]
        description: "DEM fabric restricted to grains whose four neighbours' diameters lie within this relative tolerance of their own (fabrics `dem_mono_<percent>`)."
      separations_deg:
        type: array
        uniqueItems: true
        items: {type: number, minimum: 0, exclusiveMaximum: 90}
        default: [50, 55, 60, 65, 70]
        description: "Synthetic isotropic hard-core fabrics with these minimum contact separations (fabrics `hardcore_<deg>`; 60 is the paper's monodisperse idealisation)."
      rsa_separations_deg:
        type: array
        uniqueItems: true
        items: {type: number, minimum: 0, exclusiveMaximum: 90}
        default: [60]
        description: "Random-sequential-addition fabrics with these exclusion angles (fabrics `rsa_<deg>`)."
      min_fabrics: {type: integer, minimum: 1, default: 1000, description: "A DEM-derived fabric with fewer Z = 4 grains is flagged as a small sample in the outputs."}
      n_bootstrap: {type: integer, minimum: 0, default: 10, description: "Fabric-bootstrap replicate solves for a fabric that has fewer quadruples than the scene's n_fabrics (0: none)."}
$defs:
  scene:
    type: object
    description: "One scene: the DEM keys, the seeds, the boundary layer, the loadings it solves, and the settings of its theory, fits, figures and report."
    additionalProperties: false
    required: [n_grains, seeds]
    properties:
      n_grains: {type: integer, description: Grains per packing (the paper has 17000).}
      packings_from: {type: string, description: "Another scene whose packings this scene reuses (same DEM keys, seeds a subset); its grains jobs read that scene's packings."}
      tables_from: {type: string, description: "Another scene whose tables (per seed and ensemble) this scene reuses (same DEM keys, seeds and boundary_width)."}
      diameter_min: {type: number, default: 1.0, description: "Smallest diameter (diameters are uniform in [min, max])."}
      diameter_max: {type: number, default: 1.5, description: Largest diameter.}
      seeds:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 0, maximum: 9223372036854775807}
        description: "One packing per seed; integers in [0, 2**63 - 1] (stored as int64)."
      pressure: {type: number, default: 1.0e-4, description: Target pressure P/k.}
      force_tolerance: {type: number, default: 1.0e-9, description: "Blocked: max |net force| / mean contact force."}
      pressure_tolerance: {type: number, default: 1.0e-6, description: "Blocked: |P/pressure - 1| (with stress_ratio != 1: each of |sigma_xx/target_xx - 1| and |sigma_yy/target_yy - 1|)."}
      stress_ratio: {type: number, default: 1.0, description: "Target sigma_xx / sigma_yy of the DEM (biaxial cell; pressure stays the mean stress). 1 is the isotropic packing, bit for bit. Allowed [0.8, 1.25] (edwards.dem.limits.STRESS_RATIO_RANGE); frictionless discs flow rather than block above about 1.1-1.2 (README, Biaxial stress)."}
      minimiser: {type: string, enum: [fire, lbfgs], default: fire, description: "Minimiser of the DEM's slow phase at the target pressure, before the Newton polish: fire (FIRE all the way) or lbfgs (FIRE to max|F|/<f> <= 1e-2, then L-BFGS on the enthalpy, edwards.dem.lbfgs; isotropic scenes only, refused with a stress_ratio other than 1). The ladder is FIRE either way; recorded in each packing (attribute minimiser)."}
      ladder:
        type: array
        items: {type: number, exclusiveMinimum: 0}
        default: [0.01, 0.001]
        description: "The DEM's pressure ladder: pressures relaxed first (FIRE at a loose tolerance), in this order, each only if it exceeds 3x the target pressure, before the target itself. [] compresses the random deposition directly to the target (a quench). Each at most 0.05 (edwards.dem.limits.PRESSURE_MAX). Recorded in a packing's parameters only when not the default (every packing made before the key existed used it); a scene reuses only packings of the same ladder."
      boundary_width: {type: number, minimum: 0, default: 4.0, description: "Discarded layer along each wall, in mean diameters of the packing's grains."}
      loadings:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string}
        default: [isotropic]
        description: Names of loadings (keys of the top-level `loadings`) to solve the theory for.
      figures:
        type: object
        default: {}
        additionalProperties: false
        description: Settings of the figures (edwards.figures.specs); the resampling seed is fit.seed.
        properties:
          n_resample: {type: integer, minimum: 2, default: 200, description: "Bootstrap resamples of packings (or grains) for the one-standard-error band of every DEM curve."}
          window_diameters: {type: number, exclusiveMinimum: 0, default: 30.0, description: "Fig. 2: side of the corner window, in mean diameters."}
      report:
        type: object
        default: {}
        additionalProperties: false
        description: Settings of the report's shape distances (edwards.stats.distances.shape_distances); every verdict threshold comes from the data (edwards.report.verdicts).
        properties:
          n_bootstrap: {type: integer, minimum: 20, default: 200, description: Bootstrap replicates of the shape distances between theory and DEM.}
          seed: {type: integer, minimum: 0, default: 0, description: Seed of the shape distances' bootstrap.}
      theory:
        type: object
        default: {}
        description: Settings of the transport equation's solves (rule `theory`).
        additionalProperties: false
        properties:
          modes:
            type: array
            items: {type: string}
            minItems: 1
            uniqueItems: true
            default: [separable, full]
            description: "Theory modes solved, one job and file per (loading, mode); each a non-diagnostic mode of the registry edwards.transport.modes (checked by edwards.pipeline.config): separable = eq. (4), arithmetic reading (the paper's approximation); separable_geometric = eq. (4), mean-field reading; full = the fixed point of eqs. (2)-(3). The scene's headline theory is the paper's mode (separable) if listed, else the first (edwards.transport.modes.headline). On every coordination number in the DEM's proportions (edwards.transport.mixture; isotropic loadings and the packings' fabric only): full_by_z, separable_by_z, and the diagnostic dem_p_by_z (the DEM's measured P inserted once). fne: the force network ensemble on the packings' own contact networks (edwards.fne; one job per packing, settings under `fne:`)."
          populations:
            type: array
            items: {type: integer, minimum: 3, maximum: 8}
            minItems: 1
            uniqueItems: true
            default: [3, 4, 5, 6]
            description: "Coordination numbers of the mixture modes; a listed Z with fewer than 20 interior non-rattler grains (edwards.transport.MIN_FABRICS) is left out and reported, as is every Z not listed."
          min_population: {type: integer, minimum: 20, default: 1000, description: "Mixture modes: a population solved with fewer fabrics is flagged small_sample in the theory file and the report."}
          n_bootstrap_fabrics: {type: integer, minimum: 0, default: 100, description: "Mixture modes: resamples of each population's fabrics for the bootstrap spread of its fits (0: none)."}
          fabric: {type: string, enum: [packings, synthetic], default: packings, description: Fabric source for the theory.}
          min_separation_deg: {type: number, minimum: 0, maximum: 90, default: 60.0, description: Minimum contact separation of the synthetic fabric.}
          n_fabrics: {type: integer, minimum: 20, default: 20000, description: "Fabrics (Z = 4 quadruples; in mixture modes, per population) solved; at least 20 (edwards.transport.MIN_FABRICS), and the packings must hold that many Z = 4 non-rattlers."}
          n_loads: {type: integer, minimum: 4, default: 64, description: "Load samples per fabric; at least 4 (edwards.transport.MIN_LOADS): with one the weights cannot change and every fit is degenerate."}
          seed: {type: integer, minimum: 0, default: 0, description: "Seed of the theory's random streams (fabric subsample and loads, separate streams)."}
          max_iterations: {type: integer, minimum: 1, default: 200, description: Most iterations of one solve's fixed point.}
          tolerance_l1: {type: number, exclusiveMinimum: 0, default: 1.0e-6, description: "A solve stops when the L1 change of P_ftheta per iteration falls below this (and the parameters' change below tolerance_params)."}
          tolerance_params: {type: number, exclusiveMinimum: 0, default: 1.0e-5, description: "Largest relative change per iteration of the fitted sigma and beta at which a solve stops."}
      fne:
        type: object
        default: {}
        additionalProperties: false
        description: "The force network ensemble (theory mode `fne`, edwards.fne): per packing, chains of coordinate hit-and-run on the polytope of non-negative balanced contact forces at the DEM's wall forces."
        properties:
          n_chains: {type: integer, minimum: 2, default: 4, description: "Chains per packing, from the DEM's forces, the analytic centre and near-boundary points (split R-hat compares them)."}
          n_sweeps: {type: integer, minimum: 4, default: 100, description: "Sweeps per chain (one sweep: k steps, k the null-space dimension)."}
          burn_in: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.5, description: "Fraction of each chain discarded before the diagnostics and snapshots."}
          thin: {type: integer, minimum: 1, default: 5, description: "Sweeps between stored snapshots of the kept part of each chain."}
          seed: {type: integer, minimum: 0, default: 0, description: "Seed of the numpy Generator (added to the packing's seed)."}
          radial_every: {type: integer, minimum: 0, default: 0, description: "Coordinate steps between radial moves about the analytic centre (an exact Gibbs update of the radius, edwards.fne.sampler.radial_kernel; about the cost of one step each); 0: none. Measured on a paper packing (perf/bench_fne_radial.md) they lower the largest split R-hat at 400 sweeps from 1.87 to 1.50 at equal CPU, too little for a default: off."}
          reround_sweeps: {type: integer, minimum: 0, default: 0, description: "Pilot sweeps per chain after which the coordinate frame is re-rounded by the pooled covariance of every chain's pilot coordinates (edwards.fne.sampler.pilot_covariance, shrunk toward its diagonal; the chains continue from their own states in the new, fixed frame); at most the burn-in sweeps (the pilot is burn-in); 0: the Dikin frame throughout. Same CPU per sweep (the re-rounding itself about a second). On the paper scene's eight jobs (100 sweeps, 50 of pilot; perf/bench_fne_rounding_jobs.md) it lowers the largest split R-hat from a median 3.56 to 2.16, still far above 1.1, but moves the scene's beta (mle) up by 1.5 to 5.4 combined Monte Carlo errors (Z = 3: 1.706 to 1.734; on seed 1 away from its 1600-sweep chain's value, perf/bench_fne_long.md): at this length neither sampler has converged; over 300 sweeps on two packings it is no better than the plain sampler (perf/bench_fne_rounding.md). Off."}
          move: {type: string, enum: [hit_and_run, billiard], default: billiard, description: "The chains' move: hit_and_run (coordinate sweeps in the Dikin frame) or billiard (one reflective-HMC trajectory of the uniform measure per sweep, edwards.fne.sampler.run_billiard; exact; n_sweeps, burn_in and thin then count trajectories; no radial moves or re-rounding with it). On seed 1 of the paper scene (perf/bench_fne_billiard.md) billiard with billiard_length 160 reaches a largest split R-hat of 1.05 at 4 x 10 CPU s per chain, where hit_and_run has 1.61; on the eight paper packings (perf/bench_fne_billiard_jobs.md) 4 x 100 trajectories give a largest split R-hat of 1.03-1.06 at 31-46 CPU s per packing, where 4 x 100 hit-and-run sweeps left 1.94-3.90. The default."}
          billiard_length: {type: number, exclusiveMinimum: 0, default: 160.0, description: "Largest duration of a billiard trajectory (durations uniform on [0, this]; the velocity N(0, I/k), speed about 1, so about the distance in the Dikin frame's units; ~230 reflections on a paper packing)."}
          billiard_cap: {type: integer, minimum: 0, default: 2000, description: "Most reflections of a billiard trajectory; one that needs more is rejected (its start kept; exact)."}
          billiard_cache: {type: integer, minimum: 0, default: 1024, description: "Facets whose columns D D^T e_m the billiard keeps (8 M bytes each, shared by the chains; counted in the memory estimate); a reflection off a cached facet costs O(M) instead of a pass over the (M, k) directions; at most M are kept (a larger value caches every facet met). 0: none. When more facets are met than cached (k of about 1,000, p = 1e-2 at 4,000 grains: 3,214 facets in 50 trajectories) the uncached reflections dominate: there a cache of every facet is 3.9 times faster per trajectory over a chain's first 50, fills included, and 16 times over a whole job of 4 x 100 (perf/bench_fne_cache.md)."}
          max_memory_gb: {type: number, exclusiveMinimum: 0, default: 4.0, description: "A packing whose estimated peak memory exceeds this is refused before sampling."}
      fit:
        type: object
        default: {}
        description: Settings of the DEM fits (rule `dem_fits`).
        additionalProperties: false
        properties:
          n_bootstrap: {type: integer, minimum: 10, default: 1000, description: "Bootstrap replicates (resampling packings) of the 95% intervals of the DEM fits."}
          seed: {type: integer, minimum: 0, default: 0, description: "Seed of the fits' bootstrap (also the figures' resampling seed)."}
          min_samples: {type: integer, minimum: 2, default: 20, description: A population smaller than this is reported as not fitted.}
