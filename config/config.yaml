# Which scene `snakemake` builds; pick another with `--config scene=NAME`.
scene: paper

# Scenes: everything that sets the physics and the sample sizes of one study.
# Outputs go under results/<scene>/, logs under logs/<scene>/, timings under benchmarks/<scene>/.
scenes:
  paper:
    # The paper's DEM: 17,000 discs, diameters uniform in [1.0, 1.5], hard-walled square cell.
    n_grains: 17000
    diameter_min: 1.0
    diameter_max: 1.5
    seeds: [1, 2, 3, 4, 5, 6, 7, 8]
    pressure: 1.0e-4            # target isotropic pressure P/k (dimensionless in 2-D)
    force_tolerance: 1.0e-9     # blocked: max |net force| <= this x mean contact force
    pressure_tolerance: 1.0e-6  # blocked: |P / pressure - 1| <= this
    boundary_width: 4.0         # discarded layer along each wall, in mean diameters
    loadings: [isotropic]       # one transport solve per name (see `loadings:` below)
    theory:
      # eq. (4) (the paper's approximation) first, then eqs. (2)-(3); then the theory by
      # coordination number (every Z in the DEM's proportions) and its diagnostic; and the
      # force network ensemble on the packings' own contact networks (edwards.fne)
      modes: [separable, full, separable_by_z, full_by_z, dem_p_by_z, fne]
      n_fabrics: 20000
      n_loads: 128
    fne:
      # 4 chains (DEM forces, analytic centre, two near-boundary starts) of 100 billiard
      # trajectories (fne.move, the default: reflective HMC of the uniform measure with a
      # column cache), the first half discarded, a snapshot every 5: largest split R-hat
      # 1.03-1.06 on the eight packings at 31-46 CPU s each (perf/bench_fne_billiard_jobs.md);
      # coordinate hit-and-run (move: hit_and_run) left 1.94-3.90 at this length
      n_chains: 4
      n_sweeps: 100
      thin: 5
    fit:
      n_bootstrap: 1000
  smoke:
    # A quick look and the scene the tests run: the whole workflow in about a minute.
    n_grains: 600
    diameter_min: 1.0
    diameter_max: 1.5
    seeds: [1, 2]
    pressure: 1.0e-3
    force_tolerance: 1.0e-9
    pressure_tolerance: 1.0e-6
    boundary_width: 4.0
    loadings: [isotropic, compressed_x]
    theory:
      modes: [separable, full, separable_by_z, full_by_z, dem_p_by_z, fne]
      n_fabrics: 2000
      n_loads: 16
      max_iterations: 200
    fit:
      n_bootstrap: 200
  biaxial:
    # The paper's DEM loaded biaxially: sigma_xx / sigma_yy = 1.1 at the same mean stress.
    # 1.1, not 1.5: frictionless discs flow at 1.2 and above at this size (their macroscopic
    # friction; README, "Biaxial stress"), so no blocked packing exists at 1.5.
    n_grains: 17000
    diameter_min: 1.0
    diameter_max: 1.5
    seeds: [1, 2, 3, 4, 5, 6, 7, 8]
    pressure: 1.0e-4            # target mean stress (sigma_xx + sigma_yy) / 2, in units of k
    stress_ratio: 1.1           # target sigma_xx / sigma_yy
    force_tolerance: 1.0e-9
    pressure_tolerance: 1.0e-6  # blocked: each normal stress within this of its target
    boundary_width: 4.0
    loadings: [dem]             # the theory at the DEM's own <w_x>/<w_y>
    theory:
      modes: [separable, full]
      n_fabrics: 20000
      n_loads: 128
    fit:
      n_bootstrap: 1000
  biaxial_smoke:
    # The biaxial scene at smoke sizes, for tests and quick looks.
    n_grains: 600
    diameter_min: 1.0
    diameter_max: 1.5
    seeds: [1, 2]
    pressure: 1.0e-3
    stress_ratio: 1.1
    force_tolerance: 1.0e-9
    pressure_tolerance: 1.0e-6
    boundary_width: 4.0
    loadings: [dem]
    theory:
      n_fabrics: 2000
      n_loads: 16
      max_iterations: 200
    fit:
      n_bootstrap: 200

# Mechanical loadings for the transport equation: the target ratio <w_x>/<w_y> of the
# single-grain loads (not the DEM's stress ratio). ratio 1 is the paper's isotropic case; the
# solver finds the Lagrange multipliers. `from_tables`: the ratio the scene's own DEM packings
# carry (mean w_x / mean w_y of the interior non-rattler grains, from its ensemble tables).
loadings:
  isotropic:
    ratio: 1.0
  compressed_x:
    ratio: 1.5
  dem:
    ratio: from_tables

# DEM integrator settings shared by all scenes (see README, "The DEM engine").
dem:
  dt_max: 0.5
  max_steps: 3000000

# Speed against accuracy (target `tradeoff`, outputs under results/tradeoff/; see
# edwards.tradeoff): one knob at a time varied from the base scene; each setting overrides
# scene keys (`n_seeds: k` = the first k seeds of the base; `theory:` merged key by key).
# Settings equal to the base are the base scene itself; settings that change only seeds or
# only the theory reuse the base's packings (and tables). `reference` (default: the last
# setting, the most expensive) is what the others are compared with. Generated scenes
# refit with n_bootstrap replicates (the base keeps its own).
tradeoff:
  base: paper
  n_bootstrap: 200
  loading: isotropic
  knobs:
    n_grains:
      settings:
        - {n_grains: 1000}
        - {n_grains: 4000}
        - {n_grains: 17000}
    seeds:
      settings:
        - {n_seeds: 1}
        - {n_seeds: 2}
        - {n_seeds: 4}
        - {n_seeds: 8}
    force_tolerance:
      settings:
        - {force_tolerance: 1.0e-3}
        - {force_tolerance: 1.0e-6}
        - {force_tolerance: 1.0e-9}
    pressure:
      # 4,000 grains x 4 seeds: one 17,000-grain packing at p = 1e-5 needs > 7e5 FIRE steps
      # (> 6 min on a busy core, vs ~45 s at 1e-4), too much for the 45-minute budget; the
      # p = 1e-4 setting reuses the n_grains knob's 4,000-grain packings (seeds 1-4)
      common: {n_grains: 4000, n_seeds: 4}
      settings:
        - {pressure: 1.0e-3}
        - {pressure: 1.0e-4}
        - {pressure: 1.0e-5, force_tolerance: 1.0e-8,
           note: "force_tolerance 1e-8: 1e-9 is below the float64 floor (2.7e-9 for 4,000 grains at p = 1e-5)"}
    theory_samples:
      settings:
        - {theory: {n_fabrics: 2000, n_loads: 16}}
        - {theory: {n_fabrics: 5000, n_loads: 32}}
        - {theory: {n_fabrics: 20000, n_loads: 128}}
        - {theory: {n_fabrics: 40000, n_loads: 256}}
    theory_tolerance:
      settings:
        - {theory: {tolerance_l1: 1.0e-2, tolerance_params: 1.0e-1}}
        - {theory: {tolerance_l1: 1.0e-3, tolerance_params: 1.0e-2}}
        - {theory: {tolerance_l1: 1.0e-4, tolerance_params: 1.0e-3}}
        - {theory: {tolerance_l1: 1.0e-5, tolerance_params: 1.0e-4}}

# The answer across pressure (target `pressure`, outputs under results/pressure/; see
# edwards.studies.pressure and docs/pressure.md): one generated scene per pressure
# (pressure_p1e-03, ...) from the base with `common` overrides; packings shared with any
# scene of equal DEM keys (e.g. the tradeoff study's 4,000-grain scenes). 4,000 grains x 4
# seeds: at 1e-2 one 17,000-grain FNE needs 8-17 CPU-hours (issue 33's table).
pressure:
  base: paper
  loading: isotropic
  common:
    n_grains: 4000
    seeds: [1, 2, 3, 4]
    theory: {modes: [full_by_z, dem_p_by_z, fne]}
    # the billiard's column cache holds every facet of a 4,000-grain network (M ~ 8,000-9,000
    # contacts, <= 0.65 GB): at 1e-2 (k ~ 1,000) the chains meet more facets than the base's
    # 1,024 and the uncached reflections would dominate (perf/bench_fne_cache.md)
    fne: {billiard_cache: 20000}
    fit: {n_bootstrap: 200}
  pressures:
    - {pressure: 1.0e-5, force_tolerance: 1.0e-8}   # 1e-9 is below the float64 floor at 1e-5
    - 1.0e-4
    - 1.0e-3
    - 1.0e-2
  # other packings at one of these pressures, each compared with the study's own there
  variants:
    # another protocol: compressed straight from the random deposition to 1e-3 (the study's
    # own packings at 1e-3 are compressed to 1e-2 first, then decompressed)
    - {name: quench, pressure: 1.0e-3, ladder: []}
    # another size: the paper scene itself (17,000 grains x 8 seeds at 1e-4), and 17,000
    # grains x 2 seeds at 1e-3 (k ~ 1,270: its cache of 8,000 facets, 2.2 GB, keeps the FNE
    # under fne.max_memory_gb; 300 trajectories per chain: 100 left a split R-hat of 1.16)
    - {name: n17000, pressure: 1.0e-4, scene: paper}
    - name: n17000
      pressure: 1.0e-3
      n_grains: 17000
      seeds: [1, 2]
      fne: {billiard_cache: 8000, n_sweeps: 300}

# Fabric and closure sensitivity of the theory (target `sensitivity`, outputs under
# results/<scene>/sensitivity/; see edwards.sensitivity): every (fabric, closure) is one solve
# of the isotropic transport equation with the scene's theory sample sizes.
sensitivity:
  loading: isotropic
  closures: [full, separable, separable_geometric]   # eqs. (2)-(3); eq. (4), two readings
  dem: true                              # the scene's DEM Z = 4 fabric
  monodisperse_tolerances: [0.05, 0.10]  # DEM grains whose 4 neighbours are within ±5%, ±10%
  separations_deg: [50, 55, 60, 65, 70]  # synthetic hard-core fabrics (60: monodisperse)
  rsa_separations_deg: [60]              # random sequential addition, 60 deg exclusion
  min_fabrics: 1000                      # fewer DEM-derived grains: flagged as a small sample
  n_bootstrap: 10                        # fabric-bootstrap solves when all grains are used
